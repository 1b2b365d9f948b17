// pileflow export / plot: a job's stored files, and PNG plots of them (drawn by gnuplot).
#include <spawn.h>
#include <sys/wait.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>

#include "client/cmd_common.h"
#include "client/command.h"
#include "client/snapshot_files.h"
#include "core/analysis/lab_file.h"

extern char** environ;

namespace pileflow::client {
namespace {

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
    auto split = [](const std::string& l) {
      std::vector<std::string> cells;
      std::stringstream s(l);
      std::string cell;
      while (std::getline(s, cell, ',')) cells.push_back(cell);
      if (!l.empty() && l.back() == ',') cells.emplace_back();
      return cells;
    };
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (csv.names.empty()) {
        csv.names = split(line);
        continue;
      }
      std::vector<double> row;
      for (const auto& cell : split(line)) {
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

double fit_value(const proto::Result& result, const std::string& fit, const std::string& parameter) {
  for (const auto& f : result.fits()) {
    if (f.name() != fit) continue;
    for (const auto& p : f.parameters()) {
      if (p.name() == parameter) return p.value();
    }
  }
  return std::nan("");
}

std::string number(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

fs::path write_files(const proto::Reply& reply, const fs::path& out) {
  fs::create_directories(out);
  for (const auto& [name, content] : reply.files()) {
    if (name.find('/') != std::string::npos || name.empty() || name[0] == '.') {
      throw std::runtime_error("refusing to write a file named " + name);
    }
    std::ofstream file(out / name, std::ios::binary);
    file << content;
    if (!file) throw std::runtime_error("cannot write " + (out / name).string());
  }
  std::ofstream job(out / "job.json");
  job << job_json(reply.jobs(0), true).dump(2) << "\n";
  return out;
}

proto::Reply fetch_export(const CommonOptions& common, std::int64_t id, bool snapshots = false, bool lammps = false) {
  Connection connection(common.resolved());
  proto::Request request;
  request.mutable_export_()->set_id(id);
  request.mutable_export_()->set_snapshots(snapshots);
  request.mutable_export_()->set_lammps(lammps);
  auto reply = connection.call(request);
  if (reply.jobs_size() != 1) throw std::runtime_error("pileflowd sent no job with the export");
  return reply;
}

void run_gnuplot(const fs::path& script) {
  const std::string program = "gnuplot";
  const std::string path = script.string();
  std::vector<char*> argv = {const_cast<char*>(program.c_str()), const_cast<char*>(path.c_str()), nullptr};
  pid_t pid = 0;
  if (posix_spawnp(&pid, program.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    throw std::runtime_error("cannot start gnuplot; install it (scripts/setup installs gnuplot-nox)");
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(
        "gnuplot failed on " + path +
        (WIFEXITED(status) && WEXITSTATUS(status) == 127 ? " (gnuplot not found; scripts/setup installs gnuplot-nox)" : ""));
  }
}

// Whitespace data files with blank-line separated blocks, one block per series.
class DataFile {
 public:
  explicit DataFile(fs::path path) : path_(std::move(path)) {}
  void point(std::initializer_list<double> values) {
    for (double v : values) {
      if (!std::isfinite(v)) return;
    }
    std::string line;
    for (double v : values) line += number(v) + " ";
    text_ += line + "\n";
    ++points_;
  }
  void next_block(const std::string& title) {
    if (!titles_.empty()) text_ += "\n\n";
    titles_.push_back(title);
  }
  std::size_t points() const { return points_; }
  const std::vector<std::string>& titles() const { return titles_; }
  const fs::path& path() const { return path_; }
  void save() const { std::ofstream(path_) << text_; }

 private:
  fs::path path_;
  std::string text_;
  std::vector<std::string> titles_;
  std::size_t points_ = 0;
};

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// Numbers in titles and legends: four significant digits.
std::string label(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.4g", v);
  return buffer;
}

std::string header(const fs::path& png, const std::string& title, const std::string& x, const std::string& y) {
  return "set output " + quoted(png.string()) + "\nset title " + quoted(title) + "\nset xlabel " + quoted(x) +
         "\nset ylabel " + quoted(y) + "\nunset key\nset key top left\n";
}

std::vector<std::string> plot_job(const proto::Reply& reply, const fs::path& out) {
  const auto& job = reply.jobs(0);
  const auto& result = job.result();
  const Csv measurements = Csv::parse(reply.files().at("measurements.csv"));
  const int slope = measurements.column("slope"), v_bar = measurements.column("v_bar_mm_s"),
            v_t0 = measurements.column("v_t0_mm_s"), h = measurements.column("h_mm"), h_s = measurements.column("h_s_mm");
  // One data file per plot: a row enters where its two numbers are finite.
  DataFile bulk(out / "v_bar.dat"), surface(out / "v_t0.dat"), layer(out / "h_s_over_h.dat");
  for (auto* data : {&bulk, &surface, &layer}) data->next_block("measured");
  for (const auto& row : measurements.rows) {
    const double s = row[static_cast<std::size_t>(slope)];
    bulk.point({s, row[static_cast<std::size_t>(v_bar)]});
    surface.point({s, row[static_cast<std::size_t>(v_t0)]});
    layer.point({s, row[static_cast<std::size_t>(h_s)] / row[static_cast<std::size_t>(h)]});
  }
  for (auto* data : {&bulk, &surface, &layer}) data->save();

  const double v_vib = job.spec().amplitude_mm() * 2.0 * std::numbers::pi * job.spec().frequency_hz();
  const double c = fit_value(result, "ndt_bulk", "c"), mu = fit_value(result, "ndt_bulk", "mu");
  const double c0 = fit_value(result, "ndt_surface", "c0"), a = fit_value(result, "layer", "a");
  auto ndt = [&](double coefficient) {
    return number(coefficient) + "*" + number(v_vib) + "/" + number(mu) + "**2 * x/(1-(x/" + number(mu) +
           ")**2)";
  };
  std::string script = "set terminal pngcairo noenhanced size 900,640\nset grid\n";
  std::vector<std::string> pngs;
  auto add = [&](const std::string& name) {
    pngs.push_back((out / name).string());
    return out / name;
  };
  const bool have_mu = std::isfinite(mu) && mu > 0;
  if (bulk.points() > 0) {
    script += header(add("v_bar_vs_slope.png"), "depth-averaged velocity, job " + std::to_string(job.id()),
                     "slope |grad h|", "v_bar (mm/s)");
    script += "plot " + quoted(bulk.path().string()) + " using 1:2 with points pt 7 title 'measured'";
    if (std::isfinite(c) && have_mu) {
      script += ", [0:" + number(0.98 * mu) + "] " + ndt(c) + " with lines lw 2 title 'NDT c=" + label(c) +
                " mu=" + label(mu) + "'";
    }
    script += "\n";
  }
  if (surface.points() > 0) {
    script += header(add("surface_velocity_vs_slope.png"), "surface velocity, job " + std::to_string(job.id()),
                     "slope |grad h|", "v_t0 (mm/s)");
    script += "plot " + quoted(surface.path().string()) + " using 1:2 with points pt 7 title 'measured'";
    if (std::isfinite(c0) && have_mu) {
      script += ", [0:" + number(0.98 * mu) + "] " + ndt(c0) + " with lines lw 2 title 'NDT c0=" + label(c0) + "'";
    }
    script += "\n";
  }
  if (layer.points() > 0) {
    script += header(add("h_s_over_h_vs_slope.png"), "fluidised layer, job " + std::to_string(job.id()),
                     "slope |grad h|", "h_s / h");
    script += "plot " + quoted(layer.path().string()) + " using 1:2 with points pt 7 title 'measured'";
    if (std::isfinite(a)) script += ", " + number(a) + "*x with lines lw 2 title 'a=" + label(a) + "'";
    script += "\n";
  }

  if (auto it = reply.files().find("velocity_profiles.csv"); it != reply.files().end()) {
    const Csv profiles = Csv::parse(it->second);
    const auto r = static_cast<std::size_t>(profiles.column("r_mm")), t = static_cast<std::size_t>(profiles.column("t_a_s"));
    const auto depth = static_cast<std::size_t>(profiles.column("depth_mm"));
    const auto velocity = static_cast<std::size_t>(profiles.column({"v_mm_s", "velocity_mm_s"}));
    DataFile data(out / "velocity_profiles.dat");
    std::pair<double, double> current{std::nan(""), std::nan("")};
    for (const auto& row : profiles.rows) {
      if (row[r] != current.first || row[t] != current.second) {
        current = {row[r], row[t]};
        data.next_block("r=" + label(row[r]) + " mm, t=" + label(row[t]) + " s");
      }
      data.point({row[velocity], row[depth]});
    }
    data.save();
    if (data.points() > 0) {
      script += header(add("velocity_profiles.png"), "velocity profiles, job " + std::to_string(job.id()),
                       "outward velocity (mm/s)", "depth below the surface (mm)");
      script += "set yrange [*:*] reverse\nplot ";
      for (std::size_t i = 0; i < data.titles().size(); ++i) {
        script += std::string(i ? ", " : "") + quoted(data.path().string()) + " index " + std::to_string(i) +
                  " using 1:2 with linespoints title " + quoted(data.titles()[i]);
      }
      script += "\nset yrange [*:*] noreverse\n";
    }
  }

  if (auto it = reply.files().find("profiles.csv"); it != reply.files().end()) {
    std::istringstream in(it->second);
    const auto lab = analysis::read_lab_profiles(in, "profiles.csv of job " + std::to_string(job.id()));
    DataFile data(out / "profiles.dat");
    auto snapshot = [&](const std::string& title, const std::vector<double>& h) {
      data.next_block(title);
      for (std::size_t i = 0; i < h.size(); ++i) data.point({lab.series.grid.r(i), h[i]});
    };
    if (auto settled = reply.files().find("settled_profile.csv"); settled != reply.files().end()) {
      std::istringstream settled_in(settled->second);
      const auto before = analysis::read_lab_profiles(settled_in, "settled_profile.csv");
      if (!before.series.h_mm.empty()) snapshot("settled", before.series.h_mm.front());
    }
    // Up to six frames spread over the run, first and last included.
    constexpr std::size_t kSnapshots = 6;
    const std::size_t frames = lab.series.t_s.size();
    std::size_t previous = frames;
    for (std::size_t k = 0; k < kSnapshots && frames > 0; ++k) {
      const std::size_t frame = k * (frames - 1) / (kSnapshots - 1);
      if (frame == previous) continue;
      previous = frame;
      snapshot("t=" + label(lab.series.t_s[frame]) + " s", lab.series.h_mm[frame]);
    }
    data.save();
    if (data.points() > 0) {
      script += header(add("profiles.png"), "surface profiles, job " + std::to_string(job.id()), "r (mm)", "h (mm)");
      script += "set key top right\nplot ";
      for (std::size_t i = 0; i < data.titles().size(); ++i) {
        script += std::string(i ? ", " : "") + quoted(data.path().string()) + " index " + std::to_string(i) +
                  " using 1:2 with lines lw 2 title " + quoted(data.titles()[i]);
      }
      script += "\n";
    }
  }
  if (pngs.empty()) {
    throw std::runtime_error("job " + std::to_string(job.id()) + " stored nothing to plot (no measurements or profiles)");
  }
  const fs::path script_path = out / "plot.gp";
  std::ofstream(script_path) << script;
  run_gnuplot(script_path);
  return pngs;
}

std::vector<std::string> plot_table(const nlohmann::json& table, const std::string& value, const fs::path& out) {
  if (table["by"].size() != 1) throw std::invalid_argument("plot --table needs exactly one --by field (the x axis)");
  const std::string field = table["by"][0].get<std::string>();
  DataFile data(out / ("table_" + value + "_by_" + field + ".dat"));
  data.next_block(value);
  bool numeric = true;
  for (const auto& row : table["rows"]) {
    char* end = nullptr;
    const std::string key = row["key"][field].get<std::string>();
    std::strtod(key.c_str(), &end);
    numeric = numeric && *end == '\0' && !key.empty();
  }
  int index = 0;
  std::string tics;
  for (const auto& row : table["rows"]) {
    const std::string key = row["key"][field].get<std::string>();
    const double x = numeric ? std::strtod(key.c_str(), nullptr) : index;
    if (!numeric) tics += std::string(tics.empty() ? "" : ", ") + "\"" + key + "\" " + std::to_string(index);
    ++index;
    if (!row["values"].contains(value)) continue;
    const auto& v = row["values"][value];
    data.point({x, v["mean"].get<double>(), v["sd"].is_null() ? 0.0 : v["sd"].get<double>()});
  }
  if (data.points() == 0) {
    throw std::runtime_error("no succeeded job has a value for " + value +
                             " (e.g. ndt_bulk.c, ndt_bulk.mu, ndt_bulk_mu_fixed.c, ndt_surface.c0, layer.a, repose_slope)");
  }
  data.save();
  const fs::path png = out / ("table_" + value + "_by_" + field + ".png");
  std::string script = "set terminal pngcairo noenhanced size 900,640\nset grid\nset offsets graph 0.05, graph 0.05, graph 0.05, graph 0.05\n";
  if (!numeric) script += "set xtics (" + tics + ")\n";
  script += header(png, value + " against " + field + " (mean ± sd over replicates)", field, value);
  script += "plot " + quoted(data.path().string()) + " using 1:2:3 with yerrorbars pt 7 title " + quoted(value) + "\n";
  const fs::path script_path = out / ("table_" + value + "_by_" + field + ".gp");
  std::ofstream(script_path) << script;
  run_gnuplot(script_path);
  return {png.string()};
}

struct ExportOptions {
  CommonOptions common;
  std::int64_t id = 0;
  std::string out;
  bool table = false;
  std::string by, value = "ndt_bulk.c", preset;
  std::string snapshots;  // vtk or lammps
  std::string lammps_dir;
};

// The job's stored snapshots converted to `format` in dir; returns the files written.
std::vector<fs::path> export_snapshots(const CommonOptions& common, std::int64_t id, const std::string& format,
                                       const fs::path& dir) {
  SnapshotFiles files(dir, format);
  const auto reply = fetch_export(common, id, true, false);
  // In the order of their names, which is the order of their times.
  const std::map<std::string, std::string> sorted(reply.files().begin(), reply.files().end());
  for (const auto& [name, bytes] : sorted) files.write(stored_snapshot(name, bytes));
  return files.finish();
}

std::vector<fs::path> export_lammps(const CommonOptions& common, std::int64_t id, const fs::path& dir) {
  const auto reply = fetch_export(common, id, false, true);
  fs::create_directories(dir);
  std::vector<fs::path> written;
  for (const auto& [name, content] : reply.files()) {
    if (name != "pile.data" && name != "in.pile") throw std::runtime_error("pileflowd sent an unexpected file " + name);
    std::ofstream file(dir / name, std::ios::binary);
    file << content;
    if (!file) throw std::runtime_error("cannot write " + (dir / name).string());
    written.push_back(dir / name);
  }
  return written;
}

void register_export(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<ExportOptions>();
  auto* command = app.add_subcommand("export", "write a succeeded job's CSV and JSON files to a directory");
  command->add_option("id", options->id, "job id")->required();
  command->add_option("--out", options->out, "directory (default: ./job-ID)");
  command->add_option("--snapshots", options->snapshots,
                      "also the job's grain snapshots into OUT/snapshots: vtk (.vtp per frame + snapshots.pvd, "
                      "ParaView) or lammps (dump text per frame, OVITO)")
      ->check(CLI::IsMember({"vtk", "lammps"}));
  command->add_option("--lammps", options->lammps_dir,
                      "also the settled pile as a LAMMPS data file and input script (pile.data, in.pile) into this directory");
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      const auto reply = fetch_export(options->common, options->id);
      const fs::path out = options->out.empty() ? fs::path("job-" + std::to_string(options->id)) : fs::path(options->out);
      write_files(reply, out);
      nlohmann::json files = nlohmann::json::array();
      for (const auto& [name, content] : reply.files()) files.push_back((out / name).string());
      files.push_back((out / "job.json").string());
      if (!options->snapshots.empty()) {
        for (const auto& f : export_snapshots(options->common, options->id, options->snapshots, out / "snapshots")) {
          files.push_back(f.string());
        }
      }
      if (!options->lammps_dir.empty()) {
        for (const auto& f : export_lammps(options->common, options->id, options->lammps_dir)) files.push_back(f.string());
      }
      if (options->common.json) {
        std::cout << nlohmann::json{{"id", options->id}, {"files", files}}.dump() << "\n";
      } else {
        for (const auto& file : files) std::cout << file.get<std::string>() << "\n";
      }
      return kExitOk;
    });
  });
}

void register_plot(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<ExportOptions>();
  auto* command = app.add_subcommand("plot", "PNG plots of a job (ID), or of a table column against a condition (--table)");
  command->add_option("id", options->id, "job id");
  command->add_option("--out", options->out, "directory (default: ./job-ID or ./table)");
  command->add_flag("--table", options->table, "plot a fitted value of `pileflow table` against its --by field");
  command->add_option("--by", options->by, "with --table: the spec field on the x axis");
  command->add_option("--value", options->value, "with --table: the plotted value")->capture_default_str();
  command->add_option("--preset", options->preset, "with --table: only jobs built from this preset");
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      std::vector<std::string> pngs;
      if (options->table) {
        if (options->by.empty()) throw std::invalid_argument("plot --table needs --by FIELD");
        Connection connection(options->common.resolved());
        proto::Request request;
        request.mutable_table()->add_by(options->by);
        request.mutable_table()->set_preset(options->preset);
        const auto table = nlohmann::json::parse(connection.call(request).table_json());
        const fs::path out = options->out.empty() ? fs::path("table") : fs::path(options->out);
        fs::create_directories(out);
        pngs = plot_table(table, options->value, out);
      } else {
        if (options->id <= 0) throw std::invalid_argument("plot needs a job ID, or --table --by FIELD");
        const auto reply = fetch_export(options->common, options->id);
        const fs::path out = options->out.empty() ? fs::path("job-" + std::to_string(options->id)) : fs::path(options->out);
        write_files(reply, out);
        pngs = plot_job(reply, out);
      }
      if (options->common.json) {
        std::cout << nlohmann::json{{"png", pngs}}.dump() << "\n";
      } else {
        for (const auto& png : pngs) std::cout << png << "\n";
      }
      return kExitOk;
    });
  });
}

const RegisterCommand export_command(register_export);
const RegisterCommand plot_command(register_plot);

}  // namespace
}  // namespace pileflow::client
