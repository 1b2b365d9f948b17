#pragma once
// A rough surface texture for the pattern-matching tests: random Gaussian bumps (about
// grain size) that can be drawn at any shift.
#include <cmath>
#include <random>
#include <vector>

namespace pileflow::analysis::testing {

struct Texture {
  std::vector<double> centre_mm, amplitude_mm;
  double width_mm = 0.15;

  Texture(std::uint64_t seed, double from_mm, double to_mm, double per_mm = 4.0, double amplitude = 0.05) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> where(from_mm, to_mm);
    std::normal_distribution<double> size(0.0, amplitude);
    const auto count = static_cast<std::size_t>((to_mm - from_mm) * per_mm);
    for (std::size_t i = 0; i < count; ++i) centre_mm.push_back(where(rng)), amplitude_mm.push_back(size(rng));
  }

  // Texture at r when every bump has moved outward by shift_mm.
  double at(double r, double shift_mm) const {
    double h = 0.0;
    for (std::size_t i = 0; i < centre_mm.size(); ++i) {
      const double u = (r - centre_mm[i] - shift_mm) / width_mm;
      if (std::abs(u) < 6.0) h += amplitude_mm[i] * std::exp(-0.5 * u * u);
    }
    return h;
  }
};

}  // namespace pileflow::analysis::testing
