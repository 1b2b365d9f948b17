cmake_minimum_required(VERSION 3.22)
project(pileflow VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# -O3 without -ffast-math: the hot loops must be correct under strict IEEE semantics.
# -fno-math-errno only drops the errno bookkeeping of sqrt (no result changes);
# -ffp-contract=off keeps a*b+c as two roundings everywhere, so that a vectorised loop and
# its scalar remainder give the same bits (results are independent of the thread count).
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG -fno-math-errno -ffp-contract=off")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O3 -g -fno-math-errno -ffp-contract=off")
# One instruction set for the whole build (-march). "auto", the default of a fresh build
# directory: x86-64-v3 (AVX2: 4 double lanes in the contact law instead of SSE2's 2) when
# the compiler takes it and the machine that builds has AVX2, FMA and BMI2; otherwise
# any x86-64. Empty: any x86-64, for binaries that must run on older machines (Slurm nodes
# included). Any other value is passed as -march. bench/RESULTS.md ("Instruction sets")
# measured x86-64-v3 3-14 % faster with the same state hashes. The binaries refuse to start,
# with a message, on a CPU that lacks what the build needs (core/util/cpu_check.cpp).
set(PILEFLOW_ARCH "auto" CACHE STRING "-march for the whole build (auto: x86-64-v3 where this machine has it; empty: any x86-64)")
set(PILEFLOW_MARCH "${PILEFLOW_ARCH}")
if(PILEFLOW_ARCH STREQUAL "auto")
  include(CheckCXXCompilerFlag)
  include(CheckCXXSourceRuns)
  check_cxx_compiler_flag(-march=x86-64-v3 PILEFLOW_COMPILER_HAS_X86_64_V3)
  check_cxx_source_runs([=[
    int main() {
      __builtin_cpu_init();
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi2") ? 0 : 1;
    }]=] PILEFLOW_HOST_HAS_X86_64_V3)
  if(PILEFLOW_COMPILER_HAS_X86_64_V3 AND PILEFLOW_HOST_HAS_X86_64_V3)
    set(PILEFLOW_MARCH x86-64-v3)
  else()
    set(PILEFLOW_MARCH "")
  endif()
  message(STATUS "PILEFLOW_ARCH=auto: -march=${PILEFLOW_MARCH} (empty: any x86-64)")
endif()
# The flag itself, also recorded in the provenance (core/CMakeLists.txt).
set(PILEFLOW_MARCH_FLAG "")
if(PILEFLOW_MARCH)
  set(PILEFLOW_MARCH_FLAG "-march=${PILEFLOW_MARCH}")
  add_compile_options(${PILEFLOW_MARCH_FLAG})
endif()
# Binaries land in build/ itself (ARCHITECTURE.md: build/pileflowd, build/pileflow).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

find_package(Threads REQUIRED)
find_package(OpenMP REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(cppzmq REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(GTest REQUIRED)
find_package(ZLIB REQUIRED)
find_package(benchmark QUIET)

add_compile_options(-Wall -Wextra -Wpedantic)
# The test script builds with warnings as errors, so that a new warning fails CI.
option(PILEFLOW_WERROR "Treat compiler warnings as errors" OFF)
if(PILEFLOW_WERROR)
  add_compile_options(-Werror)
endif()

# libFuzzer targets (fuzz/, scripts/fuzz): clang only. The whole build is then instrumented
# for coverage and sanitized; the replay of the seed corpora is part of every build.
option(PILEFLOW_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(PILEFLOW_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(proto)
add_subdirectory(core)
add_subdirectory(server)
add_subdirectory(client)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
add_subdirectory(fuzz)
add_subdirectory(bench)
