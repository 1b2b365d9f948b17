#pragma once
// What the plotting commands share (plot, plot --table, report): stored CSV files read as
// named columns, gnuplot data files and scripts, and running gnuplot.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "client/cmd_common.h"
#include "core/util/csv.h"

namespace pileflow::client {

namespace fs = std::filesystem;

// A CSV file as named columns of numbers (empty or non-numeric cells are NaN); lines
// starting with '#' are comments.
struct Csv {
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;

  static Csv parse(const std::string& text) {
    Csv csv;
    std::stringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (csv.names.empty()) {
        csv.names = util::split_csv_line(line);
        continue;
      }
      std::vector<double> row;
      for (const auto& cell : util::split_csv_line(line)) {
        char* end = nullptr;
        const double v = std::strtod(cell.c_str(), &end);
        row.push_back(cell.empty() || *end != '\0' ? std::nan("") : v);
      }
      row.resize(csv.names.size(), std::nan(""));
      csv.rows.push_back(std::move(row));
    }
    return csv;
  }
  int column(const std::string& name) const { return column({name}); }
  bool has(const std::string& name) const { return std::find(names.begin(), names.end(), name) != names.end(); }
  // The first of these names that the file has.
  int column(std::initializer_list<std::string> candidates) const {
    for (const auto& name : candidates) {
      for (std::size_t i = 0; i < names.size(); ++i) {
        if (names[i] == name) return static_cast<int>(i);
      }
    }
    throw std::runtime_error("the stored CSV has no column " + *candidates.begin());
  }
};

// "%.10g": numbers in data files and scripts.
std::string number(double v);

// Numbers in titles and legends: four significant digits.
std::string label(double v);

// A gnuplot string literal.
std::string quoted(const std::string& s);

// set output/title/xlabel/ylabel and the key below the plot.
std::string header(const fs::path& png, const std::string& title, const std::string& x, const std::string& y);

// Runs gnuplot on the script; its own messages go to a .log beside it, a failure quotes them.
void run_gnuplot(const fs::path& script);

// A succeeded job's stored files (or its snapshots, or its LAMMPS pile) from pileflowd.
proto::Reply fetch_export(const CommonOptions& common, std::int64_t id, bool snapshots = false, bool lammps = false);

// Whitespace data files with blank-line separated blocks, one block per series; blocks
// without a finite point are dropped (gnuplot would warn about them).
class DataFile {
 public:
  explicit DataFile(fs::path path) : path_(std::move(path)) {}
  void point(std::initializer_list<double> values) {
    for (double v : values) {
      if (!std::isfinite(v)) return;
    }
    if (blocks_.empty()) next_block("");
    std::string line;
    for (double v : values) line += number(v) + " ";
    blocks_.back().text += line + "\n";
    ++blocks_.back().points;
    ++points_;
  }
  void next_block(const std::string& title) { blocks_.push_back({title, "", 0}); }
  std::size_t points() const { return points_; }
  // Titles of the blocks that hold points, in index order of the saved file.
  std::vector<std::string> titles() const {
    std::vector<std::string> out;
    for (const auto& b : blocks_) {
      if (b.points > 0) out.push_back(b.title);
    }
    return out;
  }
  const fs::path& path() const { return path_; }
  void save() const {
    std::ofstream file(path_);
    bool first = true;
    for (const auto& b : blocks_) {
      if (b.points == 0) continue;
      file << (first ? "" : "\n\n") << b.text;
      first = false;
    }
  }

 private:
  struct Block {
    std::string title, text;
    std::size_t points;
  };
  fs::path path_;
  std::vector<Block> blocks_;
  std::size_t points_ = 0;
};


}  // namespace pileflow::client
