#include "core/ndt/mesh.h"

#include <cassert>
#include <numbers>

namespace pileflow::ndt {

Mesh::Mesh(Geometry geometry_, double radius_mm_, std::size_t cells_)
    : geometry(geometry_), radius_mm(radius_mm_), cells(cells_) {
  assert(radius_mm > 0.0 && cells > 0);
}

double Mesh::face_weight(std::size_t f) const {
  switch (geometry) {
    case Geometry::planar:
      return 1.0;
    case Geometry::axisymmetric:
      return face_r(f);
  }
  return 1.0;
}

double Mesh::cell_measure(std::size_t i) const {
  switch (geometry) {
    case Geometry::planar:
      return spacing_mm();
    case Geometry::axisymmetric: {
      const double r_in = face_r(i);
      const double r_out = face_r(i + 1);
      return 0.5 * (r_out * r_out - r_in * r_in);
    }
  }
  return spacing_mm();
}

double Mesh::volume_factor() const {
  switch (geometry) {
    case Geometry::planar:
      return 2.0;
    case Geometry::axisymmetric:
      return 2.0 * std::numbers::pi;
  }
  return 2.0;
}

double Mesh::volume(const std::vector<double>& h) const {
  assert(h.size() == cells);
  double sum = 0.0;
  for (std::size_t i = 0; i < cells; ++i) sum += cell_measure(i) * h[i];
  return volume_factor() * sum;
}

}  // namespace pileflow::ndt
