#include "core/interop/lammps_dump.h"

#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <optional>
#include <sstream>

namespace pileflow::interop {
namespace {

// Line by line through zlib (gzread passes plain files through unchanged).
class LineReader {
 public:
  explicit LineReader(const std::string& path) : path_(path), file_(gzopen(path.c_str(), "rb")) {
    if (file_ == nullptr) throw DumpError("cannot open '" + path + "'");
    gzbuffer(file_, 1 << 17);
  }
  ~LineReader() { gzclose(file_); }
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  // The next line without its end, or nullopt at the end of the file.
  std::optional<std::string> next() {
    std::string line;
    char buffer[4096];
    for (;;) {
      if (gzgets(file_, buffer, sizeof buffer) == nullptr) {
        int code = 0;
        const char* message = gzerror(file_, &code);
        if (code != Z_OK && code != Z_STREAM_END) {
          throw DumpError(where(line_ + 1) + "cannot read: " + std::string(message));
        }
        if (line.empty()) return std::nullopt;
        break;
      }
      line += buffer;
      if (!line.empty() && line.back() == '\n') break;
    }
    ++line_;
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    return line;
  }

  std::string where(std::size_t line) const { return path_ + ":" + std::to_string(line) + ": "; }
  std::string here() const { return where(line_); }
  std::size_t line_number() const { return line_; }

 private:
  std::string path_;
  gzFile file_;
  std::size_t line_ = 0;
};

std::vector<std::string> words(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  std::string w;
  while (in >> w) out.push_back(w);
  return out;
}

double to_double(const std::string& text, const LineReader& in, const std::string& what) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size()) {
    throw DumpError(in.here() + "expected a number for " + what + ", found '" + text + "'");
  }
  return value;
}

std::uint64_t to_count(const std::string& text, const LineReader& in, const std::string& what) {
  std::uint64_t value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size()) {
    throw DumpError(in.here() + "expected a non-negative integer for " + what + ", found '" + text + "'");
  }
  return value;
}

std::string expect_line(LineReader& in, const std::string& what) {
  auto line = in.next();
  if (!line) throw DumpError(in.where(in.line_number() + 1) + "the file ends where " + what + " was expected");
  return *line;
}

// Column indices of one ATOMS header.
struct Columns {
  int id = -1, type = -1, diameter = -1, radius = -1;
  int position[3] = {-1, -1, -1};
  bool scaled = false;
  int velocity[3] = {-1, -1, -1};
  int omega[3] = {-1, -1, -1};
  std::size_t count = 0;
};

Columns parse_columns(const std::vector<std::string>& header, const LineReader& in) {
  Columns c;
  c.count = header.size() - 2;  // "ITEM:" "ATOMS"
  const char* plain[3][2] = {{"x", "xu"}, {"y", "yu"}, {"z", "zu"}};
  const char* scaled[3][2] = {{"xs", "xsu"}, {"ys", "ysu"}, {"zs", "zsu"}};
  const char* velocity[3] = {"vx", "vy", "vz"};
  const char* omega[3] = {"omegax", "omegay", "omegaz"};
  bool any_plain = false, any_scaled = false;
  for (std::size_t k = 2; k < header.size(); ++k) {
    const std::string& name = header[k];
    const int index = static_cast<int>(k - 2);
    if (name == "id") c.id = index;
    if (name == "type") c.type = index;
    if (name == "diameter") c.diameter = index;
    if (name == "radius") c.radius = index;
    for (int a = 0; a < 3; ++a) {
      if (name == plain[a][0] || name == plain[a][1]) c.position[a] = index, any_plain = true;
      if (name == scaled[a][0] || name == scaled[a][1]) c.position[a] = index, any_scaled = true;
      if (name == velocity[a]) c.velocity[a] = index;
      if (name == omega[a]) c.omega[a] = index;
    }
  }
  const std::string columns = "columns of ITEM: ATOMS";
  if (c.id < 0) throw DumpError(in.here() + "missing column 'id' among the " + columns);
  if (any_plain && any_scaled) {
    throw DumpError(in.here() + "mixes scaled (xs ys zs) and unscaled (x y z) positions; use one kind");
  }
  c.scaled = any_scaled;
  for (int a = 0; a < 3; ++a) {
    if (c.position[a] < 0) {
      throw DumpError(in.here() + "missing column '" + (any_scaled ? scaled[a][0] : plain[a][0]) + "' among the " +
                      columns + " (positions x y z or scaled xs ys zs are required)");
    }
  }
  const int velocities = (c.velocity[0] >= 0) + (c.velocity[1] >= 0) + (c.velocity[2] >= 0);
  if (velocities != 0 && velocities != 3) {
    throw DumpError(in.here() + "has only some of the velocity columns vx vy vz; give all three or none");
  }
  const int spins = (c.omega[0] >= 0) + (c.omega[1] >= 0) + (c.omega[2] >= 0);
  if (spins != 0 && spins != 3) {
    throw DumpError(in.here() + "has only some of the angular velocity columns omegax omegay omegaz; give all three or none");
  }
  return c;
}

void read_box(LineReader& in, const std::vector<std::string>& header, DumpFrame& frame) {
  // "ITEM: BOX BOUNDS [xy xz yz] pp pp pp": three lines "lo hi [tilt]".
  if (std::find(header.begin(), header.end(), "xy") != header.end()) {
    throw DumpError(in.here() + "triclinic boxes are not supported (orthogonal boxes only)");
  }
  for (int a = 0; a < 3; ++a) {
    const std::string line = expect_line(in, "a BOX BOUNDS line 'lo hi'");
    const auto w = words(line);
    if (w.size() < 2) throw DumpError(in.here() + "expected 'lo hi' of the box, found '" + line + "'");
    frame.box_lo[a] = to_double(w[0], in, "the box's lower bound");
    frame.box_hi[a] = to_double(w[1], in, "the box's upper bound");
  }
}

}  // namespace

std::vector<DumpFrame> read_lammps_dump(const std::string& path) {
  LineReader in(path);
  std::vector<DumpFrame> frames;
  std::optional<std::string> pending = in.next();
  if (!pending) throw DumpError(path + ": empty file, not a LAMMPS dump (expected 'ITEM: TIMESTEP' on line 1)");
  while (pending) {
    const std::string first = *pending;
    if (words(first).empty()) {  // blank lines between frames
      pending = in.next();
      continue;
    }
    if (first.rfind("ITEM: TIMESTEP", 0) != 0) {
      throw DumpError(in.here() + "expected 'ITEM: TIMESTEP' (a LAMMPS text dump), found '" + first.substr(0, 80) +
                      "'");
    }
    DumpFrame frame;
    const auto step_words = words(expect_line(in, "the time step"));
    if (step_words.size() != 1) throw DumpError(in.here() + "expected one integer time step");
    frame.step = to_count(step_words[0], in, "the time step");
    if (!frames.empty() && frame.step <= frames.back().step) {
      throw DumpError(in.here() + "time step " + std::to_string(frame.step) + " does not increase (the frame before is " +
                      std::to_string(frames.back().step) + ")");
    }
    std::uint64_t atoms = 0;
    bool have_atoms = false, have_box = false;
    std::optional<Columns> columns;
    // Header items in any order until ATOMS.
    while (!columns) {
      const std::string line = expect_line(in, "an ITEM: line of the frame at step " + std::to_string(frame.step));
      const auto w = words(line);
      if (w.size() >= 2 && w[0] == "ITEM:" && w[1] == "NUMBER") {
        const auto n = words(expect_line(in, "the number of atoms"));
        if (n.size() != 1) throw DumpError(in.here() + "expected one integer number of atoms");
        atoms = to_count(n[0], in, "the number of atoms");
        have_atoms = true;
      } else if (w.size() >= 3 && w[0] == "ITEM:" && w[1] == "BOX" && w[2] == "BOUNDS") {
        read_box(in, w, frame);
        have_box = true;
      } else if (w.size() >= 2 && w[0] == "ITEM:" && w[1] == "ATOMS") {
        if (!have_atoms) throw DumpError(in.here() + "ITEM: ATOMS before ITEM: NUMBER OF ATOMS");
        if (w.size() == 2) throw DumpError(in.here() + "ITEM: ATOMS names no columns");
        columns = parse_columns(w, in);
        if (columns->scaled && !have_box) throw DumpError(in.here() + "scaled positions need ITEM: BOX BOUNDS before");
      } else if (w.size() == 2 && w[0] == "ITEM:" && w[1] == "TIME") {
        const auto t = words(expect_line(in, "the time"));
        if (t.size() != 1) throw DumpError(in.here() + "expected one number, the time");
        frame.time = to_double(t[0], in, "the time");
        frame.has_time = true;
      } else if (w.size() >= 2 && w[0] == "ITEM:") {
        // Another item (LIGGGHTS and newer LAMMPS add some, e.g. UNITS, TIME): skip its value line.
        expect_line(in, "the value of " + line);
      } else {
        throw DumpError(in.here() + "expected an 'ITEM:' line in the header of step " + std::to_string(frame.step) +
                        ", found '" + line.substr(0, 80) + "'");
      }
    }
    const Columns& c = *columns;
    frame.id.reserve(atoms);
    const bool velocity = c.velocity[0] >= 0;
    const bool spin = c.omega[0] >= 0;
    pending.reset();
    std::uint64_t read = 0;
    for (;;) {
      auto line = in.next();
      if (!line || line->rfind("ITEM:", 0) == 0) {
        pending = line;
        break;
      }
      const auto w = words(*line);
      if (w.empty()) continue;
      if (read == atoms) {
        throw DumpError(in.here() + "frame at step " + std::to_string(frame.step) + " has more atom lines than its " +
                        "NUMBER OF ATOMS (" + std::to_string(atoms) + ")");
      }
      if (w.size() != c.count) {
        throw DumpError(in.here() + "expected " + std::to_string(c.count) + " values (the ATOMS columns), found " +
                        std::to_string(w.size()));
      }
      frame.id.push_back(to_count(w[c.id], in, "id"));
      if (c.type >= 0) frame.type.push_back(static_cast<int>(to_count(w[c.type], in, "type")));
      double* position[3] = {nullptr, nullptr, nullptr};
      frame.x.push_back(0.0), frame.y.push_back(0.0), frame.z.push_back(0.0);
      position[0] = &frame.x.back(), position[1] = &frame.y.back(), position[2] = &frame.z.back();
      for (int a = 0; a < 3; ++a) {
        const double v = to_double(w[c.position[a]], in, "a position");
        *position[a] = c.scaled ? frame.box_lo[a] + v * (frame.box_hi[a] - frame.box_lo[a]) : v;
      }
      if (c.diameter >= 0) frame.diameter.push_back(to_double(w[c.diameter], in, "diameter"));
      else if (c.radius >= 0) frame.diameter.push_back(2.0 * to_double(w[c.radius], in, "radius"));
      if (velocity) {
        frame.vx.push_back(to_double(w[c.velocity[0]], in, "vx"));
        frame.vy.push_back(to_double(w[c.velocity[1]], in, "vy"));
        frame.vz.push_back(to_double(w[c.velocity[2]], in, "vz"));
      }
      if (spin) {
        frame.omegax.push_back(to_double(w[c.omega[0]], in, "omegax"));
        frame.omegay.push_back(to_double(w[c.omega[1]], in, "omegay"));
        frame.omegaz.push_back(to_double(w[c.omega[2]], in, "omegaz"));
      }
      ++read;
    }
    if (read != atoms) {
      throw DumpError(in.where(in.line_number()) + "frame at step " + std::to_string(frame.step) + " has " +
                      std::to_string(read) + " atom lines, its NUMBER OF ATOMS says " + std::to_string(atoms));
    }
    frames.push_back(std::move(frame));
  }
  return frames;
}

}  // namespace pileflow::interop
