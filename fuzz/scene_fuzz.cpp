// The scene reader (docs/scene-format.md): JSON bytes either parse into a validated scene or
// are refused with std::invalid_argument naming the field.
#include <nlohmann/json.hpp>

#include "core/dem/scene.h"
#include "fuzz/fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto json = nlohmann::json::parse(data, data + size, nullptr, false);
  if (json.is_discarded()) return 0;
  try {
    (void)pileflow::dem::parse_scene(json, 1);
  } catch (const std::invalid_argument&) {
  } catch (const nlohmann::json::exception&) {
  }
  return 0;
}
