#pragma once
// The finite-volume mesh of the continuum model: n equal cells on [0, R] along r (3D,
// axisymmetric) or |x| (2D, planar, the two flanks folded together). Cell i is
// [i dr, (i+1) dr]; face f sits at r_f = f dr, face 0 at the centre, face n at the disk edge.
#include <cstddef>
#include <vector>

#include "core/analysis/frame.h"

namespace pileflow::ndt {

using analysis::Geometry;

struct Mesh {
  Geometry geometry = Geometry::planar;
  double radius_mm = 0.0;
  std::size_t cells = 0;

  Mesh(Geometry geometry, double radius_mm, std::size_t cells);

  double spacing_mm() const { return radius_mm / static_cast<double>(cells); }
  double face_r(std::size_t f) const { return static_cast<double>(f) * spacing_mm(); }
  double centre_r(std::size_t i) const { return (static_cast<double>(i) + 0.5) * spacing_mm(); }

  // Weight of a face flux in the cell balance: 1 (planar) or r_f (axisymmetric).
  double face_weight(std::size_t f) const;
  // Measure of a cell, so that measure * dh/dt = weight_in * q_in - weight_out * q_out:
  // dr (planar) or (r_out^2 - r_in^2) / 2 (axisymmetric).
  double cell_measure(std::size_t i) const;
  // What turns the sum of measure * h into the pile's volume: 2 (planar: both flanks, mm^2
  // per unit width) or 2 pi (axisymmetric: mm^3).
  double volume_factor() const;

  // Volume of the whole pile for cell-average heights h (mm^2 planar, mm^3 axisymmetric).
  double volume(const std::vector<double>& h) const;
};

}  // namespace pileflow::ndt
