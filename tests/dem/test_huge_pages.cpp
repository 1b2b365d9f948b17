// The world's large arrays ask for transparent huge pages (core/dem/huge_pages.h): blocks
// of at least 2 MiB are 2 MiB-aligned and, where the kernel offers transparent huge pages
// to madvise, are backed by them once written; small blocks come from std::allocator.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>

#include "core/dem/huge_pages.h"

namespace pileflow::dem {
namespace {

// The kernel's transparent huge page mode: "always", "madvise" or "never" (the bracketed word).
[[maybe_unused]] std::string thp_mode() {
  std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  std::getline(in, line);
  const auto open = line.find('['), close = line.find(']');
  return open == std::string::npos || close == std::string::npos ? "" : line.substr(open + 1, close - open - 1);
}

// AnonHugePages (kB) of the mapping of this process that contains address p.
[[maybe_unused]] long huge_kb_at(const void* p) {
  const auto at = reinterpret_cast<std::uintptr_t>(p);
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= at && at < hi;
      continue;
    }
    if (inside && line.rfind("AnonHugePages:", 0) == 0) return std::stol(line.substr(14));
  }
  return -1;
}

TEST(HugePages, LargeArraysAreAlignedAndKeepTheirValues) {
  Array<double> big(std::size_t{4} << 20);  // 32 MiB
  ASSERT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % kHugePageBytes, 0U);
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<double>(i) * 0.5;
  Array<double> copy = big;
  copy.resize(copy.size() + 3, -1.0);  // reallocation across the allocator's paths
  for (std::size_t i = 0; i < big.size(); i += 4099) ASSERT_EQ(copy[i], static_cast<double>(i) * 0.5);
  EXPECT_EQ(copy.back(), -1.0);
  Array<double> small(100, 2.0);  // below 2 MiB: std::allocator, no alignment asked
  small.resize(400000, 3.0);       // grows past 2 MiB
  EXPECT_EQ(small[99], 2.0);
  EXPECT_EQ(small[399999], 3.0);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(small.data()) % kHugePageBytes, 0U);
}

#if defined(__SANITIZE_ADDRESS__)
#define PILEFLOW_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PILEFLOW_SANITIZED 1
#endif
#endif

// The contact list's arrays are made without values and written once, by the threads that
// own their parts (core/dem/neighbours.cpp): a resize must not write, while an element
// given a value gets it. Both at a size on huge pages and at one below them.
TEST(HugePages, UnfilledArrayWritesOnlyTheValuesItIsGiven) {
  for (const std::size_t n : {std::size_t{1000}, std::size_t{1} << 20}) {
    UnfilledArray<std::uint32_t> unfilled(n, 7U);
    EXPECT_TRUE(std::all_of(unfilled.begin(), unfilled.end(), [](std::uint32_t v) { return v == 7U; })) << n;
    const std::uint32_t* const block = unfilled.data();
    unfilled.clear();
    unfilled.resize(n);  // within the capacity: the same block, no element written
    ASSERT_EQ(unfilled.data(), block);
    EXPECT_TRUE(std::all_of(unfilled.begin(), unfilled.end(), [](std::uint32_t v) { return v == 7U; })) << n;
    unfilled.resize(n + 1, 9U);
    EXPECT_EQ(unfilled.back(), 9U);

    // The ordinary array zeroes what a resize makes.
    Array<std::uint32_t> filled(n, 7U);
    filled.clear();
    filled.resize(n);
    EXPECT_TRUE(std::all_of(filled.begin(), filled.end(), [](std::uint32_t v) { return v == 0U; })) << n;
  }
}

TEST(HugePages, WrittenLargeArrayIsOnHugePagesWhereTheKernelOffersThem) {
#ifdef PILEFLOW_SANITIZED
  GTEST_SKIP() << "AddressSanitizer's allocator maps its own memory";
#else
  const std::string mode = thp_mode();
  if (mode != "always" && mode != "madvise") GTEST_SKIP() << "transparent huge pages are '" << mode << "' here";
  Array<double> big(std::size_t{8} << 20);  // 64 MiB, written by the constructor
  for (std::size_t i = 0; i < big.size(); i += 512) big[i] = 1.0;
  EXPECT_GT(huge_kb_at(big.data()), 0) << "mode " << mode;
#endif
}

}  // namespace
}  // namespace pileflow::dem
