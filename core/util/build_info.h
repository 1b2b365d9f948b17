#pragma once
// Which code computed a number: the pileflow version, the source revision, the compiler and
// the flags of this build (recorded by CMake when the build is configured), and the physics
// version that the identical-spec cache keys on.
#include <string>

namespace pileflow::util {

// Bump whenever a change may alter any stored result (state_hash, fits, profiles): the
// physics, the integrator, the analysis, or merely the order of floating-point operations.
// A submit of a spec whose stored result has another physics version runs anew.
// 2: grains that get under the floor are removed (a job where one did changes).
// 3: a 2D world's skin is 0.45 d (was 0.3 d): its rebuilds, and so the grain order that
//    sums the forces, fall elsewhere; the last bits change at once, and with them (the
//    pile being chaotic) every 2D run follows another of its equally likely histories.
inline constexpr int kPhysicsVersion = 3;

struct BuildInfo {
  std::string version;     // project version, e.g. 0.1.0
  std::string revision;    // `git describe --always --dirty` of the source tree at configure time
  std::string compiler;    // e.g. GNU 12.2.0
  std::string flags;       // the C++ flags of the build type, e.g. -O3 -DNDEBUG ...
  std::string build_type;  // Release, Debug, ...
  int physics_version = kPhysicsVersion;
};

const BuildInfo& build_info();

// One line per field, for `--version`.
std::string version_text(const std::string& program);

// Identifies this build in checkpoints: a checkpoint written by any other build (another
// revision, compiler, flags or physics version) is refused, since its bits need not resume
// to the same result.
const std::string& build_id();

}  // namespace pileflow::util
