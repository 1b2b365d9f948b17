// Throughput of the DEM core against LAMMPS on the same scenes (issue 2, "Speed"; results
// and the command in bench/RESULTS.md).
//
// Scenes (core units d = m = g = 1):
//   2d  the paper-2d pile: R = 80 d triangle at phi_init 0.75 on a row of floor grains;
//   3d  a cone of R = 32 d at phi_init 0.55 on a hexagonal floor (>= 3e4 grains).
// Each pile is filled (fill_pile), collapses under gravity with the floor still for
// --warmup steps, and is then handed over to both codes: the same grains (ids, diameters,
// masses), positions, velocities and spins, no tangential history in either, the floor
// then vibrating at the reference condition A = 0.04 mm, f = 200 Hz (A = 0.08 d,
// f = 200 sqrt(d/g) with d = 0.5 mm, g = 9800 mm/s^2) from phase 0, full amplitude.
// Contact law of SPEC §3 with k_n = 1e4, k_t/k_n = 2/7, mu = 0.8, e = 0.8 (eta_n from
// derive_contact_law), dt = t_col/20. Ours at its default skin (0.3 d between free grains,
// 0.3 d + 2 A for pairs with a floor grain); LAMMPS at each skin of --lammps-skins.
//
// LAMMPS side, two pair styles (--lammps-styles):
//   hooke/history  pair_style gran/hooke/history k_n k_t gamma_n 0 mu 0: LAMMPS's fastest
//                  granular path. Its normal damping is mass-scaled (m_eff gamma_n v_n);
//                  gamma_n = eta_n / (m/2) makes it ours for a pair of largest grains
//                  (the per-pair cost is the same either way).
//   granular       pair_style granular, "hooke k_n eta_n damping velocity" (F_n = k_n delta
//                  - eta_n v_n, eta_n the same constant for every pair, exactly ours),
//                  "tangential linear_history k_t 0 mu": the general path.
// Both: no tangential damping, no rolling or twisting resistance; neighbor SKIN bin,
// neigh_modify delay 0 every 1 check yes, floor-floor pairs excluded; fix nve/sphere on
// the free grains (with "disc" in 2D, I = m r^2 / 2 as ours);
// floor grains moved by fix move wiggle and excluded from integration; fix gravity -z
// (-y in 2D: LAMMPS 2D is the x-y plane, our x-z plane maps to it). Per-atom density is
// chosen so that LAMMPS' mass density * 4/3 pi r^3 equals our mass (d^2 in 2D, d^3 in 3D).
//
// Both codes run the same number of steps with 1 and with 2 threads (ours: World threads;
// LAMMPS: MPI ranks, the Debian build has no OPENMP package). Ours is timed around the
// stepping (the first force evaluation excluded), LAMMPS by its own "Loop time" (setup
// excluded). grain-steps/s = (all grains, floor included, at the start) * steps / seconds.
// The runs are interleaved (ours 1, LAMMPS 1, ours 2, LAMMPS 2) so that both see the same
// machine load.
//
//   build-bench/bench_dem_vs_lammps [--scene 2d|3d|both] [--steps N2D] [--steps-3d N3D] [--warmup N]
//       [--threads 1,2] [--lmp PATH] [--mpirun CMD] [--workdir DIR] [--repeat N]
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <numbers>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "core/dem/contact_law.h"
#include "core/dem/pile.h"
#include "core/dem/rng.h"
#include "core/dem/world.h"
#include "core/interop/lammps_input.h"

namespace {

using pileflow::dem::GrainKind;
using pileflow::dem::Vec3;
using pileflow::dem::World;
using pileflow::dem::WorldConfig;
using Clock = std::chrono::steady_clock;

constexpr double kPi = std::numbers::pi;

struct Options {
  std::string scene = "both";
  std::uint64_t steps = 20000;     // 2D scene
  std::uint64_t steps_3d = 5000;   // 3D scene
  std::uint64_t warmup = 2000;
  std::vector<int> threads = {1, 2};
  std::string lmp = "lmp";
  std::string mpirun;  // default: "mpirun -np N" (with --allow-run-as-root as root)
  std::string workdir;
  int repeat = 1;
  std::vector<double> lammps_skins = {0.1, 0.2, 0.3, 0.46};
  std::optional<double> skin;  // ours, between free grains (default: the scene's dimension's)
  std::vector<std::string> lammps_styles = {"hooke/history", "granular"};
};

struct SceneDef {
  std::string name;
  int dimension;
  double radius;
  double packing_fraction;
};

// Reference vibration in core units (SPEC §1, §5): d = 0.5 mm, g = 9800 mm/s^2.
constexpr double kDiameterMm = 0.5, kGravityMmS2 = 9800.0;
double time_unit_s() { return std::sqrt(kDiameterMm / kGravityMmS2); }
double amplitude_core() { return 0.04 / kDiameterMm; }
double angular_frequency_core() { return 2.0 * kPi * 200.0 * time_unit_s(); }

WorldConfig scene_config(int dimension, double radius) {
  WorldConfig config;
  config.dimension = dimension;
  config.law = pileflow::dem::derive_contact_law({});  // the linear law at its defaults (SPEC §3)
  config.dt = pileflow::dem::collision_time(config.law) / 20.0;
  config.gravity = 1.0;
  config.removal_radius = radius;
  return config;  // floor still, default skin
}

// The handed-over state: grains in the order both codes receive them.
struct Snapshot {
  int dimension = 3;
  WorldConfig config;  // with the vibration switched on from phase 0 at t = 0
  std::vector<Vec3> position, velocity, spin;
  std::vector<double> diameter;
  std::vector<GrainKind> kind;
  std::size_t free_count() const {
    return static_cast<std::size_t>(std::count(kind.begin(), kind.end(), GrainKind::free));
  }
};

Snapshot make_snapshot(const SceneDef& scene, std::uint64_t warmup_steps) {
  const WorldConfig config = scene_config(scene.dimension, scene.radius);
  World world(config, 2);
  pileflow::dem::build_floor(world, scene.radius);
  pileflow::dem::Rng rng(1);
  pileflow::dem::FillSpec fill;
  fill.radius = scene.radius;
  fill.slope = 0.6;
  fill.packing_fraction = scene.packing_fraction;
  const auto report = pileflow::dem::fill_pile(world, fill, rng);
  std::printf("# %s: filled %zu grains at phi %.3f (max overlap %.2e after %d iterations)\n",
              scene.name.c_str(), report.grains, report.packing_fraction, report.max_overlap,
              report.iterations);
  world.advance_steps(warmup_steps);
  const auto& g = world.grains();
  Snapshot snap;
  snap.dimension = scene.dimension;
  snap.config = config;
  snap.config.floor.amplitude = amplitude_core();
  snap.config.floor.angular_frequency = angular_frequency_core();
  snap.config.floor.ramp_start = -std::numeric_limits<double>::infinity();
  snap.config.floor.ramp_duration = 0.0;  // full amplitude from t = 0
  snap.config.floor.phase_origin = 0.0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    snap.position.push_back(g.position[i]);
    snap.velocity.push_back(g.velocity[i]);
    snap.spin.push_back(g.spin[i]);
    snap.diameter.push_back(g.diameter[i]);
    snap.kind.push_back(g.kind[i]);
  }
  std::printf("# %s: after %llu warm-up steps (floor still): %zu free + %zu floor grains, "
              "kinetic energy per free grain %.3e\n",
              scene.name.c_str(), static_cast<unsigned long long>(warmup_steps), snap.free_count(),
              snap.kind.size() - snap.free_count(), world.kinetic_energy_per_free_grain());
  return snap;
}

World world_from(const Snapshot& snap, int threads) {
  World world(snap.config, threads);
  for (std::size_t i = 0; i < snap.position.size(); ++i) {
    const bool floor = snap.kind[i] == GrainKind::floor;
    // Floor grains rest at their base height; the floor motion places them (z_b(0) = 0).
    world.add_grain(snap.position[i], floor ? Vec3{} : snap.velocity[i], floor ? Vec3{} : snap.spin[i],
                    snap.diameter[i], snap.kind[i]);
  }
  return world;
}

struct Measurement {
  double seconds = 0.0;
  double cpu_seconds = 0.0;  // CPU time of all threads/ranks over the same loop
  std::uint64_t rebuilds = 0;
  std::uint64_t steps = 0;
  std::size_t grains = 0;  // at the start, floor included
  std::size_t grains_end = 0;
  double kinetic = 0.0, rotational = 0.0, mean_height = 0.0;  // free grains, at the end
  double pairs_per_grain = 0.0, touching_per_grain = 0.0;     // ours, at the end
  std::string state_hash;
  double rate() const { return static_cast<double>(grains) * static_cast<double>(steps) / seconds; }
  double cpu_rate() const { return static_cast<double>(grains) * static_cast<double>(steps) / cpu_seconds; }
};

double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Measurement run_ours(const Snapshot& snap, std::uint64_t steps, int threads) {
  World world = world_from(snap, threads);
  world.prepare();
  Measurement m;
  m.grains = world.grains().size();
  m.steps = steps;
  const std::uint64_t rebuilds_before = world.neighbour_rebuilds();
  const double cpu_start = process_cpu_seconds();
  const auto start = Clock::now();
  world.advance_steps(steps);
  m.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  m.cpu_seconds = process_cpu_seconds() - cpu_start;
  m.rebuilds = world.neighbour_rebuilds() - rebuilds_before;
  const auto& contacts = world.contacts();
  std::size_t touching = 0;
  for (std::size_t p = 0; p < contacts.size(); ++p) touching += contacts.touching[p];
  m.pairs_per_grain = static_cast<double>(contacts.size()) / static_cast<double>(world.grains().size());
  m.touching_per_grain = static_cast<double>(touching) / static_cast<double>(world.grains().size());
  const auto e = world.energies();
  m.kinetic = e.kinetic;
  m.rotational = e.rotational;
  const auto& g = world.grains();
  // Centre of mass height, as LAMMPS' xcm().
  double mz = 0.0, mass = 0.0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (g.kind[i] != GrainKind::free) continue;
    mz += g.position[i].z / g.inverse_mass[i];
    mass += 1.0 / g.inverse_mass[i];
  }
  m.mean_height = mass > 0.0 ? mz / mass : 0.0;
  m.grains_end = g.size();
  m.state_hash = world.state_hash();
  return m;
}

// --- LAMMPS ----------------------------------------------------------------------------

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The handed-over state as core/interop/lammps_input.h writes it for LAMMPS.
pileflow::interop::LammpsScene lammps_scene(const Snapshot& snap) {
  pileflow::interop::LammpsScene scene;
  scene.dimension = snap.dimension;
  scene.config = snap.config;
  scene.position = snap.position;
  scene.velocity = snap.velocity;
  scene.spin = snap.spin;
  scene.diameter = snap.diameter;
  scene.kind = snap.kind;
  return scene;
}

void write_text(const std::filesystem::path& file, const std::string& text) { std::ofstream(file) << text; }

void write_lammps_data(const Snapshot& snap, const std::filesystem::path& file) {
  write_text(file, pileflow::interop::lammps_data(lammps_scene(snap)));
}

// No removal at the disk edge (the timed runs are short); thermo at the end only, with the
// rotational energy and the height of the centre of mass that the end-state table prints.
void write_lammps_input(const Snapshot& snap, std::uint64_t steps, const std::string& style, double skin,
                        const std::filesystem::path& file) {
  pileflow::interop::LammpsRunOptions options;
  options.style = style;
  options.skin = skin;
  options.steps = steps;
  options.removal = false;
  options.extra_setup = std::string("compute rot_free free erotate/sphere\nvariable height equal xcm(free,") +
                        (snap.dimension == 2 ? "y" : "z") + ")\n";
  options.thermo_columns = "step atoms c_ke_free c_rot_free v_height";
  write_text(file, pileflow::interop::lammps_input(lammps_scene(snap), options));
}

std::string read_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::optional<Measurement> run_lammps(const Options& opt, const std::filesystem::path& dir, const std::string& input,
                                      int ranks, std::uint64_t steps, int dimension) {
  const std::string log = "log." + input + "." + std::to_string(ranks);
  std::string launcher;
  if (ranks > 1) {
    launcher = opt.mpirun.empty()
                   ? std::string("mpirun ") + (geteuid() == 0 ? "--allow-run-as-root " : "") + "-np " +
                         std::to_string(ranks) + " "
                   : opt.mpirun + " ";
  }
  const std::string cmd = "cd '" + dir.string() + "' && OMP_NUM_THREADS=1 " + launcher + opt.lmp +
                          " -in " + input + " -log " + log + " -screen none > lmp." + input + "." +
                          std::to_string(ranks) + ".out 2>&1";
  const int rc = std::system(cmd.c_str());
  const std::string text = read_file(dir / log);
  std::smatch m;
  const std::regex loop(R"(Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms)");
  if (rc != 0 || !std::regex_search(text, m, loop)) {
    std::fprintf(stderr, "LAMMPS run failed (%s, rc %d); see %s\n", cmd.c_str(), rc, (dir / log).c_str());
    return std::nullopt;
  }
  Measurement out;
  out.seconds = std::stod(m[1]);
  out.steps = std::stoull(m[3]);
  out.grains_end = std::stoull(m[4]);
  // "NN.N% CPU use with P MPI tasks": the tasks' mean CPU share of the loop time.
  const std::regex cpu(R"(([0-9.]+)% CPU use with (\d+) MPI tasks)");
  std::smatch c;
  if (std::regex_search(text, c, cpu)) out.cpu_seconds = out.seconds * std::stod(c[1]) / 100.0 * std::stod(c[2]);
  const std::regex builds(R"(Neighbor list builds = (\d+))");
  std::smatch b;
  if (std::regex_search(text, b, builds)) out.rebuilds = std::stoull(b[1]);
  // The thermo lines at step 0 and at the last step: step atoms ke rot height.
  const std::regex row(R"(\n\s*(\d+)\s+(\d+)\s+([0-9.eE+-]+)\s+([0-9.eE+-]+)\s+([0-9.eE+-]+))");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), row); it != std::sregex_iterator(); ++it) {
    const auto& r = *it;
    if (std::stoull(r[1]) == 0) out.grains = std::stoull(r[2]);
    if (std::stoull(r[1]) == steps) {
      out.kinetic = std::stod(r[3]);
      // compute erotate/sphere assumes I = 0.4 m r^2; in 2D nve/sphere disc integrates
      // I = 0.5 m r^2, so the disc energy is 1.25 times the printed value.
      out.rotational = std::stod(r[4]) * (dimension == 2 ? 1.25 : 1.0);
      out.mean_height = std::stod(r[5]);
    }
  }
  return out;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) out.push_back(item);
  return out;
}
std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  for (const auto& item : split(s)) out.push_back(std::stoi(item));
  return out;
}

std::string load() {
  std::string s = read_file("/proc/loadavg");
  return s.substr(0, s.find(' '));
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  for (int a = 1; a < argc; ++a) {
    const std::string key = argv[a];
    auto value = [&]() -> std::string {
      if (a + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", key.c_str());
        std::exit(2);
      }
      return argv[++a];
    };
    if (key == "--scene") opt.scene = value();
    else if (key == "--steps") opt.steps = std::stoull(value());
    else if (key == "--steps-3d") opt.steps_3d = std::stoull(value());
    else if (key == "--warmup") opt.warmup = std::stoull(value());
    else if (key == "--threads") opt.threads = parse_list(value());
    else if (key == "--lmp") opt.lmp = value();
    else if (key == "--mpirun") opt.mpirun = value();
    else if (key == "--workdir") opt.workdir = value();
    else if (key == "--repeat") opt.repeat = std::stoi(value());
    else if (key == "--skin") opt.skin = std::stod(value());
    else if (key == "--lammps-skins") {
      opt.lammps_skins.clear();
      for (const auto& item : split(value())) opt.lammps_skins.push_back(std::stod(item));
    } else if (key == "--lammps-styles") opt.lammps_styles = split(value());
    else {
      std::fprintf(stderr,
                   "usage: bench_dem_vs_lammps [--scene 2d|3d|both] [--steps N] [--steps-3d N] [--warmup N] [--threads 1,2]\n"
                   "       [--lmp PATH] [--mpirun CMD] [--workdir DIR] [--repeat N]\n"
                   "       [--skin OURS] [--lammps-skins 0.1,0.2,0.3,0.46] [--lammps-styles hooke/history,granular]\n");
      return 2;
    }
  }
  std::vector<SceneDef> scenes;
  if (opt.scene == "2d" || opt.scene == "both") scenes.push_back({"paper-2d", 2, 80.0, 0.75});
  if (opt.scene == "3d" || opt.scene == "both") scenes.push_back({"cone-3d-R32", 3, 32.0, 0.55});
  namespace fs = std::filesystem;
  const fs::path root = opt.workdir.empty() ? fs::temp_directory_path() / ("pileflow-lammps-" + std::to_string(getpid()))
                                            : fs::path(opt.workdir);
  fs::create_directories(root);
  std::printf("# work dir %s; load average %s\n", root.c_str(), load().c_str());

  struct LammpsRun {
    std::string style;
    double skin;
    std::optional<Measurement> m;
  };
  struct Row {
    std::string scene;
    std::size_t grains;
    std::uint64_t steps;
    int threads;
    double skin;  // ours
    Measurement ours;
    std::vector<LammpsRun> lammps;
    // The fastest run of one style (by wall time), or null.
    const LammpsRun* fastest(const std::string& style) const {
      const LammpsRun* best = nullptr;
      for (const auto& run : lammps) {
        if (run.style != style || !run.m) continue;
        if (!best || run.m->seconds < best->m->seconds) best = &run;
      }
      return best;
    }
  };
  auto input_name = [](const std::string& style, double skin) {
    std::string name = "in." + style + "." + num(skin);
    std::replace(name.begin(), name.end(), '/', '-');
    return name;
  };
  std::vector<Row> rows;
  for (const auto& scene : scenes) {
    const std::uint64_t steps = scene.dimension == 2 ? opt.steps : opt.steps_3d;
    Snapshot snap = make_snapshot(scene, opt.warmup);
    snap.config.skin = opt.skin.value_or(WorldConfig::default_skin(scene.dimension));
    const fs::path dir = root / scene.name;
    fs::create_directories(dir);
    write_lammps_data(snap, dir / "scene.data");
    for (const auto& style : opt.lammps_styles) {
      for (double skin : opt.lammps_skins) write_lammps_input(snap, steps, style, skin, dir / input_name(style, skin));
    }
    std::string hash_first;
    for (int rep = 0; rep < opt.repeat; ++rep) {
      for (int threads : opt.threads) {
        std::printf("# %s: %d thread(s), ours ... (load %s)\n", scene.name.c_str(), threads, load().c_str());
        std::fflush(stdout);
        Row row{scene.name, snap.position.size(), steps, threads, snap.config.skin, run_ours(snap, steps, threads), {}};
        if (hash_first.empty()) hash_first = row.ours.state_hash;
        std::printf("#   ours %.2f s (%.2f CPU s, %.3e grain-steps per CPU s), %.2f candidate pairs and %.2f touching "
                    "per grain, %llu rebuilds, state hash %s (%s the first run's)\n",
                    row.ours.seconds, row.ours.cpu_seconds, row.ours.cpu_rate(), row.ours.pairs_per_grain,
                    row.ours.touching_per_grain,
                    static_cast<unsigned long long>(row.ours.rebuilds), row.ours.state_hash.c_str(),
                    row.ours.state_hash == hash_first ? "same as" : "DIFFERENT from");
        for (const auto& style : opt.lammps_styles) {
          for (double skin : opt.lammps_skins) {
            std::printf("# %s: %d rank(s), LAMMPS %s skin %g ... (load %s)\n", scene.name.c_str(), threads,
                        style.c_str(), skin, load().c_str());
            std::fflush(stdout);
            LammpsRun run{style, skin, run_lammps(opt, dir, input_name(style, skin), threads, steps, scene.dimension)};
            if (run.m) std::printf("#   LAMMPS %.2f s, %llu rebuilds\n", run.m->seconds,
                                   static_cast<unsigned long long>(run.m->rebuilds));
            row.lammps.push_back(run);
          }
        }
        rows.push_back(row);
      }
    }
  }

  std::printf("\nEvery LAMMPS run (grain-steps/s by wall time; ratio = ours / that run):\n");
  std::printf("| scene | threads | style | skin | rebuilds | grain-steps/s | ours/LAMMPS |\n");
  std::printf("|---|---:|---|---:|---:|---:|---:|\n");
  for (const auto& r : rows) {
    std::printf("| %s | %d | ours | %.2f/%.2f | %llu | %.3e | 1 |\n", r.scene.c_str(), r.threads, r.skin,
                r.skin + 2.0 * amplitude_core(), static_cast<unsigned long long>(r.ours.rebuilds),
                r.ours.rate());
    for (const auto& run : r.lammps) {
      if (run.m) {
        std::printf("| %s | %d | %s | %g | %llu | %.3e | %.2f |\n", r.scene.c_str(), r.threads, run.style.c_str(),
                    run.skin, static_cast<unsigned long long>(run.m->rebuilds), run.m->rate(),
                    r.ours.rate() / run.m->rate());
      } else {
        std::printf("| %s | %d | %s | %g | - | failed | - |\n", r.scene.c_str(), r.threads, run.style.c_str(), run.skin);
      }
    }
  }
  std::printf("\nAgainst each style's fastest skin (wall time, and per CPU second):\n");
  std::printf("| scene | grains | steps | threads | ours grain-steps/s | style | best skin | LAMMPS grain-steps/s | ours/LAMMPS | ours/LAMMPS per CPU-s |\n");
  std::printf("|---|---:|---:|---:|---:|---|---:|---:|---:|---:|\n");
  for (const auto& r : rows) {
    for (const auto& style : opt.lammps_styles) {
      const LammpsRun* best = r.fastest(style);
      if (!best) continue;
      const double cpu_ratio = best->m->cpu_seconds > 0.0 ? r.ours.cpu_rate() / best->m->cpu_rate() : 0.0;
      std::printf("| %s | %zu | %llu | %d | %.3e | %s | %g | %.3e | %.2f | %.2f |\n", r.scene.c_str(), r.grains,
                  static_cast<unsigned long long>(r.steps), r.threads, r.ours.rate(), style.c_str(), best->skin,
                  best->m->rate(), r.ours.rate() / best->m->rate(), cpu_ratio);
    }
  }
  std::printf("\nOurs: speed-up of each thread count over one thread (wall time):\n");
  for (const auto& r : rows) {
    for (const auto& base : rows) {
      if (base.scene == r.scene && base.threads == 1 && r.threads != 1) {
        std::printf("# %s: %d threads %.2fx one thread\n", r.scene.c_str(), r.threads, r.ours.rate() / base.ours.rate());
        break;
      }
    }
  }
  std::printf("\nEnd state (free grains; chaotic, so only the statistics should agree; LAMMPS at each style's fastest skin):\n");
  std::printf("| scene | threads | code | seconds | rebuilds | grains end | kinetic | rotational | mean height |\n");
  std::printf("|---|---:|---|---:|---:|---:|---:|---:|---:|\n");
  for (const auto& r : rows) {
    std::printf("| %s | %d | ours | %.2f | %llu | %zu | %.4g | %.4g | %.4f |\n", r.scene.c_str(), r.threads,
                r.ours.seconds, static_cast<unsigned long long>(r.ours.rebuilds), r.ours.grains_end, r.ours.kinetic,
                r.ours.rotational, r.ours.mean_height);
    for (const auto& style : opt.lammps_styles) {
      const LammpsRun* best = r.fastest(style);
      if (!best) continue;
      const Measurement& m = *best->m;
      std::printf("| %s | %d | LAMMPS %s | %.2f | %llu | %zu | %.4g | %.4g | %.4f |\n", r.scene.c_str(), r.threads,
                  style.c_str(), m.seconds, static_cast<unsigned long long>(m.rebuilds), m.grains_end, m.kinetic,
                  m.rotational, m.mean_height);
    }
  }
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("\n# load average at the end %s; peak RSS of this process %ld KiB\n", load().c_str(), usage.ru_maxrss);
  return 0;
}
