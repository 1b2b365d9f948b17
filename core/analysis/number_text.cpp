#include "core/analysis/number_text.h"

#include <array>
#include <charconv>
#include <cmath>

namespace pileflow::analysis {

std::string number_text(double value) {
  if (std::isnan(value)) return "NaN";
  std::array<char, 32> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

}  // namespace pileflow::analysis
