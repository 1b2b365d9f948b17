// Compiled for any x86-64 whatever the build's -march (core/CMakeLists.txt), so that the
// check itself runs on the CPU it refuses. The build passes PILEFLOW_MARCH and one
// PILEFLOW_CPU_NEEDS_<FEATURE> per feature macro the compiler defines for that -march.
#include "core/util/cpu_check.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>

#ifndef PILEFLOW_MARCH
#define PILEFLOW_MARCH ""
#endif

namespace pileflow::util {

std::size_t build_cpu_features(CpuFeature* out) {
  std::size_t count = 0;
  __builtin_cpu_init();
  // __builtin_cpu_supports takes only a literal, hence one line per feature.
#define PILEFLOW_FEATURE(name) out[count++] = {name, __builtin_cpu_supports(name) != 0}
#ifdef PILEFLOW_CPU_NEEDS_SSSE3
  PILEFLOW_FEATURE("ssse3");
#endif
#ifdef PILEFLOW_CPU_NEEDS_SSE4_1
  PILEFLOW_FEATURE("sse4.1");
#endif
#ifdef PILEFLOW_CPU_NEEDS_SSE4_2
  PILEFLOW_FEATURE("sse4.2");
#endif
#ifdef PILEFLOW_CPU_NEEDS_POPCNT
  PILEFLOW_FEATURE("popcnt");
#endif
#ifdef PILEFLOW_CPU_NEEDS_AVX
  PILEFLOW_FEATURE("avx");
#endif
#ifdef PILEFLOW_CPU_NEEDS_AVX2
  PILEFLOW_FEATURE("avx2");
#endif
#ifdef PILEFLOW_CPU_NEEDS_FMA
  PILEFLOW_FEATURE("fma");
#endif
#ifdef PILEFLOW_CPU_NEEDS_BMI
  PILEFLOW_FEATURE("bmi");
#endif
#ifdef PILEFLOW_CPU_NEEDS_BMI2
  PILEFLOW_FEATURE("bmi2");
#endif
#ifdef PILEFLOW_CPU_NEEDS_AVX512F
  PILEFLOW_FEATURE("avx512f");
#endif
#ifdef PILEFLOW_CPU_NEEDS_AVX512CD
  PILEFLOW_FEATURE("avx512cd");
#endif
#ifdef PILEFLOW_CPU_NEEDS_AVX512BW
  PILEFLOW_FEATURE("avx512bw");
#endif
#ifdef PILEFLOW_CPU_NEEDS_AVX512DQ
  PILEFLOW_FEATURE("avx512dq");
#endif
#ifdef PILEFLOW_CPU_NEEDS_AVX512VL
  PILEFLOW_FEATURE("avx512vl");
#endif
#if !defined(__clang__)  // clang 14 does not know these names
#ifdef PILEFLOW_CPU_NEEDS_F16C
  PILEFLOW_FEATURE("f16c");
#endif
#ifdef PILEFLOW_CPU_NEEDS_LZCNT
  PILEFLOW_FEATURE("lzcnt");
#endif
#ifdef PILEFLOW_CPU_NEEDS_MOVBE
  PILEFLOW_FEATURE("movbe");
#endif
#endif
#undef PILEFLOW_FEATURE
  return count;
}

const char* build_march() { return PILEFLOW_MARCH; }

bool cpu_mismatch(const CpuFeature* features, std::size_t count, const char* march, char* message,
                  std::size_t size) {
  char missing[256] = "";
  for (std::size_t k = 0; k < count; ++k) {
    if (features[k].present) continue;
    if (missing[0] != '\0') std::strncat(missing, ", ", sizeof missing - std::strlen(missing) - 1);
    std::strncat(missing, features[k].name, sizeof missing - std::strlen(missing) - 1);
  }
  if (missing[0] == '\0') return false;
  std::snprintf(message, size,
                "pileflow was built for -march=%s and this CPU lacks %s. Build it for any x86-64 instead: "
                "PILEFLOW_ARCH= scripts/build (or cmake -DPILEFLOW_ARCH=).",
                march, missing);
  return true;
}

namespace {

// Runs before the constructors of the rest of the program (priority 101 comes first).
[[gnu::constructor(101)]] void refuse_an_unsupported_cpu() {
  CpuFeature features[kMaxCpuFeatures];
  const std::size_t count = build_cpu_features(features);
  char message[512];
  if (!cpu_mismatch(features, count, build_march(), message, sizeof message)) return;
  std::fprintf(stderr, "%s\n", message);
  std::_Exit(70);  // EX_SOFTWARE
}

}  // namespace

}  // namespace pileflow::util
