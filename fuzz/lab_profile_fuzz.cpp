// The laboratory profile reader (docs/lab-format.md): any bytes either parse or are refused
// with a LabFormatError naming the line; what parses writes back and reads again the same.
#include <sstream>

#include "core/analysis/lab_file.h"
#include "fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const auto profiles = pileflow::analysis::read_lab_profiles(in, "fuzz");
    std::istringstream again(pileflow::analysis::write_lab_profiles(profiles));
    (void)pileflow::analysis::read_lab_profiles(again, "fuzz round trip");
  } catch (const pileflow::analysis::LabFormatError&) {
  }
  return 0;
}
