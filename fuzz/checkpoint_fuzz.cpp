// The job checkpoint decoder behind its envelope: the input is a checkpoint body (the job
// state and its world, as written after the spec hash). The target seals it as this build
// would (magic, build id, spec hash, checksum), so every input reaches the content checks:
// counts, enums, configurations. Seeds: real checkpoints of tiny_spec() (make_seeds).
#include <cstring>

#include "core/dem/bytes.h"
#include "core/job/dem_job.h"
#include "core/job/spec.h"
#include "core/util/build_info.h"
#include "fuzz/checkpoint_seal.h"
#include "fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const pileflow::proto::JobSpec spec = pileflow::fuzz::tiny_spec();
  const std::string sealed = pileflow::fuzz::seal(std::string(reinterpret_cast<const char*>(data), size), spec);
  try {
    pileflow::job::check_checkpoint(sealed, spec);
  } catch (const pileflow::job::CheckpointRefused&) {
  }
  return 0;
}
