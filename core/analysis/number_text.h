#pragma once
// Shortest text that reads back to the same double; "NaN" for NaN (CSV and table output).
#include <string>

namespace pileflow::analysis {

std::string number_text(double value);

}  // namespace pileflow::analysis
