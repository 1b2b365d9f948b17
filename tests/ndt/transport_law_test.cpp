// The NDT law v_bar(s) of SPEC §8 and its continuation above the cap.
#include <gtest/gtest.h>

#include <cmath>

#include "core/ndt/face_flux.h"
#include "core/ndt/transport_law.h"

namespace pileflow::ndt {
namespace {

TransportLaw reference_law() {
  TransportLaw law;
  law.c = 0.1;
  law.mu = 0.45;
  law.v_vib_mm_s = 50.0;
  return law;
}

TEST(TransportLaw, MatchesSpecFormulaBelowTheCap) {
  const TransportLaw law = reference_law();
  const double k = 0.1 * 50.0 / (0.45 * 0.45);  // c v_vib / mu^2
  EXPECT_DOUBLE_EQ(law.mobility_mm_s(), k);
  for (double s : {0.0, 0.01, 0.2, 0.4, 0.449}) {
    EXPECT_NEAR(law.velocity(s), k * s / (1.0 - (s / 0.45) * (s / 0.45)), 1e-12 * k) << s;
  }
  // s = mu/2: v_bar = K (mu/2) / (3/4) = (2/3) K mu.
  EXPECT_NEAR(law.velocity(0.225), 2.0 / 3.0 * k * 0.45, 1e-12);
}

TEST(TransportLaw, DerivativeMatchesFiniteDifferences) {
  const TransportLaw law = reference_law();
  for (double s : {0.05, 0.2, 0.4, 0.44, 0.6}) {
    const double step = 1e-7;
    const double numeric = (law.velocity(s + step) - law.velocity(s - step)) / (2.0 * step);
    EXPECT_NEAR(law.velocity_derivative(s), numeric, 1e-5 * numeric) << s;
  }
}

TEST(TransportLaw, ContinuationIsTheTangentAtTheCap) {
  const TransportLaw law = reference_law();
  const double cap = law.slope_cap();
  EXPECT_DOUBLE_EQ(cap, (1.0 - law.cap_margin) * law.mu);
  const double above = cap + 0.1;
  EXPECT_NEAR(law.velocity(above), law.velocity(cap) + 0.1 * law.velocity_derivative(cap),
              1e-12 * law.velocity(above));
  EXPECT_DOUBLE_EQ(law.velocity_derivative(above), law.velocity_derivative(cap));
  EXPECT_TRUE(std::isfinite(law.velocity(10.0 * law.mu)));
}

TEST(FaceFlux, IsMonotoneInBothNeighbours) {
  // The property behind the scheme's positivity (docs/ndt.md): d q / d h_inner >= 0 and
  // d q / d h_outer <= 0 for all non-negative heights, also across the cap.
  const TransportLaw law = reference_law();
  const double dr = 0.1;
  for (double inner : {0.0, 0.01, 1.0, 2.0, 5.0}) {
    for (double outer : {0.0, 0.01, 1.0, 2.0, 5.0}) {
      const FaceFlux q = interior_face_flux(law, inner, outer, dr);
      EXPECT_GE(q.d_inner, 0.0) << inner << " " << outer;
      EXPECT_LE(q.d_outer, 0.0) << inner << " " << outer;
      EXPECT_GE(q.flux * (inner - outer), 0.0) << "flux runs downslope";
    }
    EXPECT_GE(edge_face_flux(law, inner, dr).flux, 0.0);
    EXPECT_GE(edge_face_flux(law, inner, dr).d_inner, 0.0);
  }
}

}  // namespace
}  // namespace pileflow::ndt
