#pragma once
// The two spaces the core simulates in, as compile-time policies for the force loop and
// the contact law (core/dem/contact_batch.h). Grain state is kept as Vec3 in both (2D
// runs use the x-z plane with y = 0); a 2D world steps on a copy in the plane's
// components (Vector and Spin below; World::PlanarGrains), and the law works on (x, z)
// and the spin about y only, so a 2D step does no arithmetic on components that are zero.
#include "core/dem/vec3.h"

namespace pileflow::dem {

// A vector in the x-z plane.
struct Vec2 {
  double x = 0.0, z = 0.0;
};
constexpr Vec2 operator-(const Vec2& a, const Vec2& b) { return {a.x - b.x, a.z - b.z}; }
constexpr Vec2& operator+=(Vec2& a, const Vec2& b) {
  a.x += b.x;
  a.z += b.z;
  return a;
}
constexpr Vec2 operator*(double s, const Vec2& a) { return {s * a.x, s * a.z}; }
constexpr double dot(const Vec2& a, const Vec2& b) { return a.x * b.x + a.z * b.z; }

struct Planar {
  static constexpr int dimension = 2;
  using Vector = Vec2;
  using Spin = double;  // the y component; x and z are zero
};

struct Spatial {
  static constexpr int dimension = 3;
  using Vector = Vec3;
  using Spin = Vec3;
};

}  // namespace pileflow::dem
