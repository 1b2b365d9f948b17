#pragma once
// A periodic sector about the z axis (3D): the grains live in the wedge 0 <= phi < angle,
// and the wedge is the whole pile's repeating unit. A grain that leaves through one face
// re-enters through the other, rotated by the angle (position, velocity and spin), and
// contacts across the faces are found through images (docs/physics.md, "Periodic
// sectors"):
//  - At every neighbour rebuild each real grain near face 0 gets one image, the grain
//    rotated by +angle, which lies just beyond face `angle`. A contact across the faces is
//    then always one pair (a real grain near face `angle`, the image of a real grain near
//    face 0), listed once; images never pair with images.
//  - An image follows its owner every step, and the force and torque it receives are
//    rotated back onto the owner before the closing half kick.
//  - Near the axis a grain would meet its own image. A frictionless post of radius
//    `post_radius` keeps every grain far enough out that no grain is near both faces
//    (minimum_post_radius).
#include <cmath>
#include <numbers>

#include "core/dem/vec3.h"

namespace pileflow::dem {

struct SectorRotation {
  double c = 1.0, s = 0.0;  // cos and sin of the rotation angle about z

  static SectorRotation by(double angle) {
    // Exact for the quarter turns, so that 90 and 180 degree sectors map lattices exactly.
    const double quarters = angle / (0.5 * std::numbers::pi);
    if (quarters == std::round(quarters)) {
      static constexpr double kCos[4] = {1.0, 0.0, -1.0, 0.0}, kSin[4] = {0.0, 1.0, 0.0, -1.0};
      const auto q = static_cast<int>(((static_cast<long>(std::round(quarters)) % 4) + 4) % 4);
      return {kCos[q], kSin[q]};
    }
    return {std::cos(angle), std::sin(angle)};
  }
  Vec3 operator()(const Vec3& v) const { return {c * v.x - s * v.y, s * v.x + c * v.y, v.z}; }
  SectorRotation inverse() const { return {c, -s}; }
};

// Distance from x to the half-plane of face 0 (phi = 0: y = 0, x >= 0), for a grain in or
// near the wedge: y where x >= 0, else the distance to the axis.
inline double distance_to_face_zero(const Vec3& x) { return x.x >= 0.0 ? x.y : std::hypot(x.x, x.y); }

// The smallest distance from the axis at which a grain centre is within `reach` of no more
// than one face of a wedge of this angle: the faces are 2 r sin(angle / 2) apart at radius
// r, so r sin(angle / 2) >= reach. `reach` is the contact range of the neighbour list
// (largest diameter plus the floor pairs' skin).
inline double minimum_centre_radius(double angle, double reach) { return reach / std::sin(0.5 * angle); }

// The smallest post radius for which no free grain centre (at least min_radius outside the
// post: the smallest grain radius) comes closer to the axis than that.
inline double minimum_post_radius(double angle, double reach, double min_radius) {
  return minimum_centre_radius(angle, reach) - min_radius;
}

// Whether the hexagonal floor layer with a site on the axis maps onto itself under the
// rotation by `angle`: for multiples of 60 degrees.
inline bool hexagonal_floor_repeats(double angle) {
  const double sixths = angle / (std::numbers::pi / 3.0);
  return std::fabs(sixths - std::round(sixths)) < 1e-12;
}

}  // namespace pileflow::dem
