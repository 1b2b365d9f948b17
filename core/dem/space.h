#pragma once
// The two spaces the core simulates in, as compile-time policies for the force loop.
// Grain state is stored as Vec3 in both (2D runs use the x-z plane with y = 0); the force
// loop loads it into the space's own vector type so that a 2D run does no work on the
// components that are zero: Spatial is plain 3D, Planar keeps (x, z) and the spin about y.
#include "core/dem/vec3.h"

namespace pileflow::dem {

// A vector in the x-z plane.
struct Vec2 {
  double x = 0.0, z = 0.0;
  constexpr Vec2& operator+=(const Vec2& o) { x += o.x; z += o.z; return *this; }
  constexpr Vec2& operator-=(const Vec2& o) { x -= o.x; z -= o.z; return *this; }
  constexpr Vec2& operator*=(double s) { x *= s; z *= s; return *this; }
};
constexpr Vec2 operator+(Vec2 a, const Vec2& b) { return a += b; }
constexpr Vec2 operator-(Vec2 a, const Vec2& b) { return a -= b; }
constexpr Vec2 operator*(Vec2 a, double s) { return a *= s; }
constexpr Vec2 operator*(double s, Vec2 a) { return a *= s; }
constexpr double dot(const Vec2& a, const Vec2& b) { return a.x * b.x + a.z * b.z; }

struct Planar {
  static constexpr int dimension = 2;
  using Vector = Vec2;
  using Spin = double;  // the y component; x and z are zero
  static Vector vector(const Vec3& v) { return {v.x, v.z}; }
  static Spin spin(const Vec3& w) { return w.y; }
  static Vec3 to_vec3(const Vector& v) { return {v.x, 0.0, v.z}; }
  static Vec3 spin_to_vec3(Spin s) { return {0.0, s, 0.0}; }
  // (s e_y) x n for n in the plane.
  static Vector spin_cross(Spin s, const Vector& n) { return {s * n.z, -s * n.x}; }
  // The y component of a x b for a, b in the plane (the others are zero).
  static Spin cross(const Vector& a, const Vector& b) { return a.z * b.x - a.x * b.z; }
};

struct Spatial {
  static constexpr int dimension = 3;
  using Vector = Vec3;
  using Spin = Vec3;
  static Vector vector(const Vec3& v) { return v; }
  static Spin spin(const Vec3& w) { return w; }
  static Vec3 to_vec3(const Vector& v) { return v; }
  static Vec3 spin_to_vec3(const Spin& s) { return s; }
  static Vector spin_cross(const Spin& s, const Vector& n) { return dem::cross(s, n); }
  static Spin cross(const Vector& a, const Vector& b) { return dem::cross(a, b); }
};

}  // namespace pileflow::dem
