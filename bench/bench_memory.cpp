// Memory per grain at the paper-3d scale (issue 2, "Speed"; bench/RESULTS.md).
//
// Builds the paper-3d scene the way a job does (floor, random fill of the R = 80 d cone at
// phi_init 0.55, gravity on, floor still) and steps it; reports the process's peak resident
// memory (VmHWM) over the whole run and over the stepping alone (the peak is reset after
// the fill through /proc/self/clear_refs), and what the World's own arrays hold, per grain
// (floor grains included), contact histories and neighbour lists included. The stepping
// ends with a forced neighbour rebuild, so that the peak includes a rebuild that carries
// contact histories over.
//
//   build-bench/bench_memory [--radius R] [--steps N] [--threads N]
#include <algorithm>
#include <chrono>
#include <limits>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "core/dem/contact_law.h"
#include "core/dem/pile.h"
#include "core/dem/rng.h"
#include "core/dem/world.h"
#include "core/job/spec.h"

namespace {

using pileflow::dem::World;

long status_kib(const std::string& field) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(field + ":", 0) == 0) return std::stol(line.substr(field.size() + 1));
  }
  return -1;
}

bool reset_peak() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";
  return static_cast<bool>(out);
}

template <class T, class Allocator>
std::size_t bytes(const std::vector<T, Allocator>& v) {
  return v.capacity() * sizeof(T);
}

}  // namespace

int main(int argc, char** argv) {
  const auto spec = pileflow::job::preset("paper-3d");
  double radius = spec.disk_radius_mm() / spec.grain_diameter_mm();
  int steps = 300;
  int threads = 1;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string key = argv[a];
    if (key == "--radius") radius = std::stod(argv[a + 1]);
    else if (key == "--steps") steps = std::stoi(argv[a + 1]);
    else if (key == "--threads") threads = std::stoi(argv[a + 1]);
  }
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const long baseline = status_kib("VmRSS");

  pileflow::dem::WorldConfig config;
  config.dimension = 3;
  config.law = pileflow::dem::derive_contact_law(pileflow::job::contact_parameters(spec));
  config.dt = pileflow::dem::collision_time(config.law) / spec.dt_fraction();
  config.removal_radius = radius;
  // As a job's world while it settles: the floor's amplitude is known (floor pairs get its
  // excursion in their skin) and the vibration has not started.
  config.floor.amplitude = spec.amplitude_mm() / spec.grain_diameter_mm();
  config.floor.ramp_start = std::numeric_limits<double>::infinity();
  World world(config, threads);
  pileflow::dem::build_floor(world, radius);
  pileflow::dem::Rng rng(spec.seed());
  pileflow::dem::FillSpec fill;
  fill.radius = radius;
  fill.slope = spec.initial_slope();
  fill.packing_fraction = spec.fill_fraction();
  fill.min_diameter = spec.min_diameter_ratio();
  const auto report = pileflow::dem::fill_pile(world, fill, rng);
  const long fill_peak = status_kib("VmHWM");
  const double fill_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const bool reset = reset_peak();

  const auto t1 = Clock::now();
  world.advance_steps(static_cast<std::uint64_t>(steps));
  // A rebuild with contact histories in place (the first one, at prepare, has none): the
  // old list, the histories in id form and the new list are alive at once.
  world.request_rebuild();
  world.step();
  ++steps;
  const double step_s = std::chrono::duration<double>(Clock::now() - t1).count();
  const long step_peak = status_kib("VmHWM");
  const long rss = status_kib("VmRSS");

  const auto& g = world.grains();
  const auto& c = world.contacts();
  const std::size_t grain_bytes = bytes(g.position) + bytes(g.velocity) + bytes(g.spin) + bytes(g.force) +
                                  bytes(g.torque) + bytes(g.diameter) + bytes(g.inverse_mass) +
                                  bytes(g.inverse_inertia) + bytes(g.id) + bytes(g.kind) + bytes(g.floor_base_z);
  const std::size_t pair_bytes = bytes(c.first) + bytes(c.second) + bytes(c.spring) + bytes(c.touching);
  const std::size_t end_bytes = bytes(c.pair_begin) + bytes(c.block_begin);
  const std::size_t reference_bytes = g.size() * sizeof(pileflow::dem::Vec3);  // positions at the last rebuild
  const double n = static_cast<double>(g.size());
  std::size_t touching = 0;
  for (std::size_t p = 0; p < c.size(); ++p) {
    const auto u = c.history(p);
    if (u.x != 0.0 || u.y != 0.0 || u.z != 0.0) ++touching;
  }

  std::printf("paper-3d scale: R = %.1f d, %zu grains (%zu free filled at phi %.3f, %d fill iterations), "
              "%zu candidate pairs (%.2f per grain), %zu with history\n",
              radius, g.size(), report.grains, report.packing_fraction, report.iterations, c.size(),
              static_cast<double>(c.size()) / n, touching);
  std::printf("fill %.1f s, %d steps %.1f s (%.3e grain-steps/s, %d thread(s)), %llu rebuilds\n", fill_s, steps,
              step_s, n * steps / step_s, threads, static_cast<unsigned long long>(world.neighbour_rebuilds()));
  std::printf("process RSS before building %ld KiB\n", baseline);
  std::printf("peak RSS (VmHWM) build + fill:           %8ld KiB = %6.0f bytes/grain\n", fill_peak,
              1024.0 * fill_peak / n);
  if (reset) {
    std::printf("peak RSS (VmHWM) during the %d steps:   %8ld KiB = %6.0f bytes/grain\n", steps, step_peak,
                1024.0 * step_peak / n);
  } else {
    std::printf("(could not reset VmHWM; the peak over the whole run is %ld KiB)\n", step_peak);
  }
  std::printf("peak RSS over the whole process:          %8ld KiB = %6.0f bytes/grain\n",
              std::max(fill_peak, step_peak), 1024.0 * std::max(fill_peak, step_peak) / n);
  std::printf("RSS at the end                            %8ld KiB = %6.0f bytes/grain\n", rss, 1024.0 * rss / n);
  std::printf("World arrays at the end: grains %.0f, pairs %.0f, pair ends %.0f, rebuild reference %.0f "
              "= %.0f bytes/grain\n",
              grain_bytes / n, pair_bytes / n, end_bytes / n, reference_bytes / n,
              (grain_bytes + pair_bytes + end_bytes + reference_bytes) / n);
  return 0;
}
