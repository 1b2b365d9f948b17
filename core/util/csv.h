#pragma once
// The cells of one line of our CSV files (no quoting: our files hold numbers and plain
// names); a trailing comma gives a last, empty cell.
#include <sstream>
#include <string>
#include <vector>

namespace pileflow::util {

inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

}  // namespace pileflow::util
