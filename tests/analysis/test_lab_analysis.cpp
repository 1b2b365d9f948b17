// A laboratory file generated from a known transport law: the pile evolves by the NDT law
// with known c (SPEC §10, axisymmetric, explicit finite volumes written here), its surface
// texture moves at the NDT surface velocity with known c0, the "laser" samples it at 50 Hz
// on 800 pixels of 50 um with noise and dropouts. analyze_laboratory must give c and c0 back.
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "core/analysis/fits.h"
#include "core/analysis/lab_file.h"
#include "core/analysis/laboratory.h"
#include "tests/analysis/synthetic_surface.h"

namespace pileflow::analysis {
namespace {

constexpr double mu = 0.45, c_true = 0.002, c0_true = 0.006;
constexpr double amplitude = 0.04, frequency = 200.0;
const double v_vib = amplitude * 2 * std::numbers::pi * frequency;

struct Pile {
  static constexpr double R = 40.0, dr = 0.25;
  static constexpr std::size_t cells = 160;
  std::vector<double> h;
  Pile() : h(cells) {
    for (std::size_t j = 0; j < cells; ++j) h[j] = 2.0 + 0.36 * (R - (j + 0.5) * dr);  // truncated cone
  }
  // Downhill slope at face j + 1/2 (face `cells - 1` is the disk edge: the last face's slope).
  double face_slope(std::size_t j) const {
    const std::size_t k = std::min(j, cells - 2);
    return -(h[k + 1] - h[k]) / dr;
  }
  double slope_at(double r) const {
    const double u = std::clamp(r / dr - 1.0, 0.0, double(cells - 1));
    const auto j = static_cast<std::size_t>(std::min(u, double(cells - 2)));
    const double w = u - j;
    return (1 - w) * face_slope(j) + w * face_slope(j + 1);
  }
  void step(double dt, double c) {
    std::vector<double> flux(cells);  // r q at face j + 1/2
    for (std::size_t j = 0; j < cells; ++j) {
      const double h_face = j + 1 < cells ? 0.5 * (h[j] + h[j + 1]) : h[j];
      const double s = std::clamp(face_slope(j), -0.98 * mu, 0.98 * mu);
      flux[j] = (j + 1) * dr * h_face * ndt_velocity(c, mu, v_vib, s);
    }
    for (std::size_t j = 0; j < cells; ++j) {
      const double inner = j == 0 ? 0.0 : flux[j - 1];
      h[j] -= dt * (flux[j] - inner) / ((j + 0.5) * dr * dr);
    }
  }
  double height_at(double r) const {
    const double u = std::clamp(r / dr - 0.5, 0.0, double(cells - 1));
    const auto j = static_cast<std::size_t>(std::min(u, double(cells - 2)));
    const double w = u - j;
    return (1 - w) * h[j] + w * h[j + 1];
  }
};

std::string generate_file(std::uint64_t seed) {
  Pile pile;
  testing::Texture texture(seed, -2.0, 45.0);
  std::mt19937_64 rng(seed + 17);
  std::normal_distribution<double> sensor(0.0, 0.005);
  std::uniform_real_distribution<double> chance(0.0, 1.0);

  std::ostringstream out;
  out << "# pileflow-profiles v1\n# geometry: axisymmetric\n# pixel_pitch_mm: 0.050\n# frame_rate_hz: 50.0\n"
      << "# amplitude_mm: " << amplitude << "\n# frequency_hz: " << frequency << "\n# grain_diameter_mm: 0.5\n"
      << "# repose_slope: " << mu << "\n# disk_radius_mm: 40.0\nt_s";
  for (int i = 0; i < 800; ++i) out << ",h_" << i;
  out << "\n";
  out.precision(6);
  const double dt = 1e-4;
  const int steps_per_frame = 200;  // 0.02 s
  for (int frame = 0; frame <= 250; ++frame) {
    out << std::fixed << frame * 0.02;
    for (int i = 0; i < 800; ++i) {
      const double r = i * 0.05;
      out << ",";
      if (chance(rng) < 0.005) continue;  // dropout
      out << pile.height_at(r) + texture.at(r, 0.0) + sensor(rng);
    }
    out << "\n";
    for (int k = 0; k < steps_per_frame; ++k) {
      pile.step(dt, c_true);
      if (k % 10 == 9) {  // move the texture every 1 ms at the surface velocity
        for (auto& p : texture.centre_mm) {
          if (p > 0.0 && p < Pile::R) p += 10 * dt * ndt_velocity(c0_true, mu, v_vib, pile.slope_at(p));
        }
      }
    }
  }
  return out.str();
}

TEST(LabAnalysis, RecoversCAndC0OfTheLawThatMadeTheFile) {
  std::istringstream in(generate_file(3));
  const LabProfiles profiles = read_lab_profiles(in, "generated");
  const LabAnalysis lab = analyze_laboratory(profiles, LabOptions{});
  const auto& c = lab.result.fits.ndt_bulk_mu_fixed;
  const auto& c0 = lab.result.fits.ndt_surface;
  for (const auto& row : lab.result.measurements) {
    std::printf("t %.3f r %4.1f h %.3f s %.4f vbar %.4f (law %.4f) vt0 %.4f (law %.4f)\n", row.t_s, row.r_mm, row.h_mm,
                row.slope, row.v_bar_mm_s, ndt_velocity(c_true, mu, v_vib, row.slope), row.v_t0_mm_s,
                ndt_velocity(c0_true, mu, v_vib, row.slope));
  }
  std::printf("c = %.5f +- %.5f (%zu points), c0 = %.5f +- %.5f (%zu points)\n", c.parameters[0].value,
              c.parameters[0].std_error, c.used.size(), c0.parameters[0].value, c0.parameters[0].std_error, c0.used.size());
  ASSERT_TRUE(c.ok) << c.note;
  ASSERT_TRUE(c0.ok) << c0.note;
  EXPECT_GE(c.used.size(), 40u);  // 12 times x 4 radii, minus any refused
  EXPECT_NEAR(c.parameters[0].value, c_true, 0.05 * c_true);
  EXPECT_NEAR(c0.parameters[0].value, c0_true, 0.10 * c0_true);
  EXPECT_DOUBLE_EQ(c.fixed[0].value, mu);
}

}  // namespace
}  // namespace pileflow::analysis
