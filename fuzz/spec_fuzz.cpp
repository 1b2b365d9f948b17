// JobSpec from JSON (as `--spec FILE` reads it) and from `--set key=value` lines, then the one
// validation. First byte even: the rest is a JSON JobSpec; odd: newline-separated
// assignments applied to small-2d. Refusals (SpecError, a JSON error) are fine.
#include <sstream>

#include <google/protobuf/util/json_util.h>

#include "core/job/spec.h"
#include "fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  pileflow::proto::JobSpec spec = pileflow::job::preset("small-2d");
  try {
    if (data[0] % 2 == 0) {
      pileflow::proto::JobSpec from_file;
      if (!google::protobuf::util::JsonStringToMessage(text, &from_file).ok()) return 0;
      spec.MergeFrom(from_file);
    } else {
      std::stringstream lines(text);
      std::string line;
      while (std::getline(lines, line)) pileflow::job::apply_assignment(spec, line);
    }
    pileflow::job::validate(spec);
    (void)pileflow::job::spec_hash(spec);
    (void)pileflow::job::analysis_radii_mm(spec);
  } catch (const pileflow::job::SpecError&) {
  }
  return 0;
}
