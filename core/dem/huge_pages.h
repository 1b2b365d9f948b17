#pragma once
// The large per-grain and per-pair arrays on transparent huge pages. At the paper-3d
// scale these arrays (hundreds of MB) are streamed every step, and with 4 KiB pages the
// partner lookups of the force pass miss the TLB as well as the cache; 2 MiB pages cover
// 512 times more memory per TLB entry. Blocks of at least 2 MiB are aligned to 2 MiB and
// the kernel is asked for huge pages there (madvise MADV_HUGEPAGE, which takes effect
// where transparent huge pages are "always" or "madvise"; elsewhere the advice is ignored
// and the memory is the same, on 4 KiB pages). Smaller blocks come from std::allocator.
// The values stored are the same either way: only the page size changes.
#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <limits>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

namespace pileflow::dem {

inline constexpr std::size_t kHugePageBytes = std::size_t{2} << 20;

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() noexcept = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>& /*other*/) noexcept {}

  // Whether a block of n elements is large enough for huge pages (allocate and deallocate agree).
  static bool huge(std::size_t n) noexcept { return n * sizeof(T) >= kHugePageBytes; }

  T* allocate(std::size_t n) {
    // The rounding up below must not overflow.
    if (n > (std::numeric_limits<std::size_t>::max() - kHugePageBytes) / sizeof(T)) throw std::bad_array_new_length();
    if (!huge(n)) return std::allocator<T>{}.allocate(n);
    const std::size_t bytes = n * sizeof(T);
    const std::size_t rounded = (bytes + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes;
    void* p = std::aligned_alloc(kHugePageBytes, rounded);
    if (p == nullptr) throw std::bad_alloc();
    // Advice only: if the kernel refuses, the block keeps 4 KiB pages.
    (void)madvise(p, rounded, MADV_HUGEPAGE);
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (huge(n)) std::free(p);
    else std::allocator<T>{}.deallocate(p, n);
  }
  friend bool operator==(const HugePageAllocator& /*a*/, const HugePageAllocator& /*b*/) noexcept { return true; }
};

// A per-grain or per-pair array of the world.
template <class T>
using Array = std::vector<T, HugePageAllocator<T>>;

// The same allocator, but an element made without a value (resize, or the constructor that
// takes a count) is left as the memory was: not zeroed. For arrays whose every element is
// written before it is read, by the threads that use them: the contact list and the
// rebuild's scratch arrays, some of them tens of MB at the paper-3d scale, where one thread
// zeroing them all first cost milliseconds per rebuild. Elements given a value are made
// as usual.
template <class T>
struct UnfilledHugePageAllocator : HugePageAllocator<T> {
  static_assert(std::is_trivially_copyable_v<T> && std::is_trivially_destructible_v<T>,
                "only elements that a copy of their bytes makes may be left unfilled");
  template <class U>
  struct rebind {
    using other = UnfilledHugePageAllocator<U>;
  };
  UnfilledHugePageAllocator() noexcept = default;
  template <class U>
  UnfilledHugePageAllocator(const UnfilledHugePageAllocator<U>& /*other*/) noexcept {}

  template <class U>
  void construct(U* /*p*/) noexcept {}
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

template <class T>
using UnfilledArray = std::vector<T, UnfilledHugePageAllocator<T>>;

}  // namespace pileflow::dem
