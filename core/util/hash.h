#pragma once
// FNV-1a 64-bit over bytes, and its hex form: the spec hash (core/job) and the state hash
// (core/dem) both use it, so it lives below both.
#include <cstddef>
#include <cstdint>
#include <string>

namespace pileflow::util {

std::uint64_t fnv1a64(const void* data, std::size_t size, std::uint64_t seed = 1469598103934665603ULL);
std::string hex64(std::uint64_t value);

}  // namespace pileflow::util
