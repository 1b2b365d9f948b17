#pragma once
// Synthetic laser-profiler files of a relaxing pile whose transport law is known, for the
// laboratory analysis (SPEC §7.7, §9). What is in a file:
//
// - the height: a cone on the whole disk relaxed by the continuum NDT model with known c
//   and mu (ndt::solve, SPEC §10; free outflow at the edge, so the last millimetres are
//   thinner than two grains);
// - a grain-scale texture of Gaussian bumps carried outward at the NDT surface velocity
//   v_t0 = (c0 v_vib / mu²) s / (1 - (s/mu)²) of the local slope and time, each bump born
//   at a random place and dying after a finite life (so the correlation decays), faded
//   out where the pile is under 1.5 grains thick;
// - what does not move: the bare disk's own texture where the pile is thinner than a
//   grain, and a fixed pattern of the sensor on every pixel;
// - white sensor noise, and dropouts in runs of a few pixels.
//
// The file goes through write_lab_profiles and read_lab_profiles, so the reader is part
// of every test that uses it. The truth of a file is its spec (c, c0 = c0_over_c c, mu).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <sstream>
#include <vector>

#include "core/analysis/lab_file.h"
#include "core/ndt/solve.h"

namespace pileflow::analysis::testing {

struct LabFileSpec {
  Geometry geometry = Geometry::axisymmetric;
  double c = 0.05;
  double c0_over_c = 2.0;
  double mu = 0.45;
  double cone_slope = 0.35;        // initial slope of the cone (base = the disk)
  double surface_velocity_mm_s = 3.0;  // v_t0 at the cone slope: sets v_vib
  double frequency_hz = 100.0;
  double grain_d_mm = 0.5;
  double disk_radius_mm = 40.0;
  double pitch_mm = 0.05;          // 800 pixels
  double frame_rate_hz = 50.0;
  double duration_s = 5.0;
  double sensor_noise_mm = 0.025;
  double dropout_fraction = 0.002;
  double dropout_run_px = 4.0;     // mean run length
  double texture_amplitude_mm = 0.05;
  double texture_width_mm = 0.15;
  double texture_per_mm = 4.0;
  double texture_life_s = 1.0;     // mean life of a bump
  double texture_jitter_mm = 0.003;  // random step of each bump per frame
  double disk_texture_mm = 0.04;   // the bare disk's roughness (fixed)
  double fixed_pattern_mm = 0.008;  // the sensor's fixed pattern (fixed)
  bool texture_moves = true;       // false: the texture stands still (for refusal tests)
  std::uint64_t seed = 1;

  double c0() const { return c * c0_over_c; }
  double v_vib_mm_s() const {
    const double ratio = cone_slope / mu;
    return surface_velocity_mm_s / (c0() / (mu * mu) * cone_slope / (1.0 - ratio * ratio));
  }
};

struct GeneratedFile {
  std::string text;     // the file, in the `# pileflow-profiles v1` format
  LabProfiles profiles; // read back from text
};

// The noiseless pile behind a file: the continuum NDT model's frames on its 0.1 mm cells.
inline ndt::Solution relaxed_pile(const LabFileSpec& spec) {
  ndt::Problem problem;
  problem.geometry = spec.geometry;
  problem.law = {spec.c, spec.mu, spec.v_vib_mm_s()};
  problem.disk_radius_mm = spec.disk_radius_mm;
  problem.cells = static_cast<std::size_t>(std::lround(spec.disk_radius_mm / 0.1));
  problem.initial = ndt::Cone{spec.cone_slope, spec.disk_radius_mm};
  problem.duration_s = spec.duration_s;
  problem.sample_rate_hz = spec.frame_rate_hz;
  problem.max_time_step_s = 5e-3;
  return ndt::solve(problem);
}

inline GeneratedFile generate_lab_file(const LabFileSpec& spec) {
  const double v_vib = spec.v_vib_mm_s();
  const ndt::Solution solution = relaxed_pile(spec);
  const ProfileSeries& cells = solution.cell_profiles;

  const auto height = [&](std::size_t frame, double r) {  // linear between cell centres, clamped
    const auto& h = cells.h_mm[frame];
    const double u = std::clamp((r - cells.grid.r0_mm) / cells.grid.pitch_mm, 0.0, static_cast<double>(h.size() - 1));
    const auto j = std::min(static_cast<std::size_t>(u), h.size() - 2);
    const double w = u - static_cast<double>(j);
    return (1 - w) * h[j] + w * h[j + 1];
  };
  const ndt::TransportLaw surface_law{spec.c0(), spec.mu, v_vib};
  const auto surface_velocity = [&](std::size_t frame, double r) {  // outward, downslope
    const double s = (height(frame, r - 0.25) - height(frame, r + 0.25)) / 0.5;
    return s >= 0.0 ? surface_law.velocity(s) : -surface_law.velocity(-s);
  };

  std::mt19937_64 rng(spec.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double R = spec.disk_radius_mm;

  struct Bump {
    double r, amplitude, age, life;
  };
  const auto newborn = [&](double age_fraction) {
    const double life = spec.texture_life_s * (0.5 + uniform(rng));
    return Bump{R * uniform(rng), spec.texture_amplitude_mm * gauss(rng), age_fraction * life, life};
  };
  std::vector<Bump> bumps;
  const auto count = static_cast<std::size_t>(spec.texture_per_mm * R);
  for (std::size_t k = 0; k < count; ++k) bumps.push_back(newborn(uniform(rng)));

  const auto pixels = static_cast<std::size_t>(std::lround(R / spec.pitch_mm));
  std::vector<double> disk_texture(pixels, 0.0), fixed_pattern(pixels);
  for (std::size_t k = 0; k < static_cast<std::size_t>(spec.texture_per_mm * R); ++k) {
    const double centre = R * uniform(rng), amplitude = spec.disk_texture_mm * gauss(rng);
    for (std::size_t i = 0; i < pixels; ++i) {
      const double u = (static_cast<double>(i) * spec.pitch_mm - centre) / spec.texture_width_mm;
      if (std::abs(u) < 5.0) disk_texture[i] += amplitude * std::exp(-0.5 * u * u);
    }
  }
  for (auto& v : fixed_pattern) v = spec.fixed_pattern_mm * gauss(rng);

  LabProfiles profiles;
  profiles.header = {spec.geometry, spec.pitch_mm, 0.0, spec.frame_rate_hz, v_vib / (2 * std::numbers::pi * spec.frequency_hz),
                     spec.frequency_hz, spec.grain_d_mm, spec.mu, R};
  profiles.series.grid = {spec.geometry, 0.0, spec.pitch_mm, pixels};
  const double frame_s = 1.0 / spec.frame_rate_hz;
  const int substeps = 10;
  const double p_start = spec.dropout_fraction / spec.dropout_run_px;
  for (std::size_t frame = 0; frame < cells.t_s.size(); ++frame) {
    std::vector<double> h(pixels);
    std::vector<double> texture(pixels, 0.0);
    for (const auto& b : bumps) {
      const double envelope = std::sin(std::numbers::pi * std::clamp(b.age / b.life, 0.0, 1.0));
      const auto centre = static_cast<long>(std::lround(b.r / spec.pitch_mm));
      const auto reach = static_cast<long>(5.0 * spec.texture_width_mm / spec.pitch_mm) + 1;
      for (long i = std::max(0L, centre - reach); i <= std::min(static_cast<long>(pixels) - 1, centre + reach); ++i) {
        const double u = (static_cast<double>(i) * spec.pitch_mm - b.r) / spec.texture_width_mm;
        texture[static_cast<std::size_t>(i)] += envelope * b.amplitude * std::exp(-0.5 * u * u);
      }
    }
    for (std::size_t i = 0; i < pixels; ++i) {
      const double r = static_cast<double>(i) * spec.pitch_mm;
      const double pile = height(frame, r), layer = pile / spec.grain_d_mm;
      const double moving = std::clamp(layer - 0.5, 0.0, 1.0), bare = std::clamp(1.0 - layer, 0.0, 1.0);
      h[i] = pile + moving * texture[i] + bare * disk_texture[i] + fixed_pattern[i] + spec.sensor_noise_mm * gauss(rng);
    }
    for (std::size_t i = 0; i < pixels; ++i) {
      if (uniform(rng) >= p_start) continue;
      const auto run = static_cast<std::size_t>(std::ceil(-spec.dropout_run_px * std::log(1.0 - uniform(rng))));
      for (std::size_t k = i; k < std::min(pixels, i + run); ++k) h[k] = std::numeric_limits<double>::quiet_NaN();
    }
    profiles.series.t_s.push_back(cells.t_s[frame]);
    profiles.series.h_mm.push_back(std::move(h));

    if (frame + 1 == cells.t_s.size()) break;
    for (int k = 0; k < substeps; ++k) {  // to the next frame: the slope field blended in time
      const double w = (k + 0.5) / substeps, dt = frame_s / substeps;
      for (auto& b : bumps) {
        if (spec.texture_moves) b.r += dt * ((1 - w) * surface_velocity(frame, b.r) + w * surface_velocity(frame + 1, b.r));
        b.age += dt;
      }
    }
    for (auto& b : bumps) {
      b.r += spec.texture_jitter_mm * gauss(rng);
      if (b.age >= b.life || b.r < 0.0 || b.r > R) b = newborn(0.0);
    }
  }

  GeneratedFile out;
  out.text = write_lab_profiles(profiles);
  std::istringstream in(out.text);
  out.profiles = read_lab_profiles(in, "generated");
  return out;
}

// The battery's files: planar and axisymmetric alternately, c0/c in [1.5, 3], sensor noise
// 0.02-0.03 mm, the other parameters drawn from ranges around the study's, all from `index`.
inline LabFileSpec battery_spec(std::uint64_t index) {
  std::mt19937_64 rng(7919 * index + 11);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  LabFileSpec spec;
  spec.geometry = index % 2 == 0 ? Geometry::axisymmetric : Geometry::planar;
  spec.c = 0.03 + 0.04 * uniform(rng);
  spec.c0_over_c = 1.5 + 1.5 * uniform(rng);
  spec.mu = 0.42 + 0.13 * uniform(rng);
  spec.cone_slope = spec.mu * (0.7 + 0.12 * uniform(rng));
  spec.surface_velocity_mm_s = 2.0 + 4.0 * uniform(rng);
  spec.sensor_noise_mm = 0.02 + 0.005 * static_cast<double>(index % 3);
  spec.texture_life_s = 0.6 + 0.8 * uniform(rng);
  spec.seed = 1000 + index;
  return spec;
}

}  // namespace pileflow::analysis::testing
