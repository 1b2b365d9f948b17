#pragma once
// The instruction set a build was made for (-march, CMake's PILEFLOW_ARCH) against the CPU
// it runs on. A binary built for AVX2 would die of an illegal instruction somewhere on an
// older CPU; instead every pileflow program checks at start-up, before any other code of
// ours runs, and stops with a message that names what is missing and how to rebuild.
// Plain arrays and characters only: this code must not share a template instance with
// code built for the wider instruction set.
#include <cstddef>

namespace pileflow::util {

struct CpuFeature {
  const char* name;  // as the compiler's __builtin_cpu_supports names it: "avx2", "fma", ...
  bool present;
};

inline constexpr std::size_t kMaxCpuFeatures = 24;

// The features the build's -march relies on, each with whether this CPU has it, into
// `out` (room for kMaxCpuFeatures); returns how many. None for a build for any x86-64.
std::size_t build_cpu_features(CpuFeature* out);

// The build's -march ("" for any x86-64).
const char* build_march();

// Whether a feature is missing; if so, the message the programs print goes to `message`
// (truncated to `size`).
bool cpu_mismatch(const CpuFeature* features, std::size_t count, const char* march, char* message,
                  std::size_t size);

}  // namespace pileflow::util
