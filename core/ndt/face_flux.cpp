#include "core/ndt/face_flux.h"

#include <cmath>

namespace pileflow::ndt {

FaceFlux interior_face_flux(const TransportLaw& law, double h_inner, double h_outer,
                            double spacing_mm) {
  const double sigma = (h_inner - h_outer) / spacing_mm;
  const double slope = std::abs(sigma);
  const double direction = sigma < 0.0 ? -1.0 : 1.0;
  const double h_face = 0.5 * (h_inner + h_outer);
  const double v = direction * law.velocity(slope);  // odd in sigma
  const double dv_dsigma = law.velocity_derivative(slope);  // even in sigma
  FaceFlux out;
  out.flux = h_face * v;
  out.d_inner = 0.5 * v + h_face * dv_dsigma / spacing_mm;
  out.d_outer = 0.5 * v - h_face * dv_dsigma / spacing_mm;
  return out;
}

FaceFlux edge_face_flux(const TransportLaw& law, double h_last, double spacing_mm) {
  const double h = h_last > 0.0 ? h_last : 0.0;
  const double slope = 2.0 * h / spacing_mm;
  FaceFlux out;
  out.flux = 0.5 * h * law.velocity(slope);
  out.d_inner = 0.5 * law.velocity(slope) + h * law.velocity_derivative(slope) / spacing_mm;
  return out;
}

}  // namespace pileflow::ndt
