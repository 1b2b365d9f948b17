#pragma once
// The contact of SPEC §3 written once over a number type T that is either one double
// (one pair) or a SIMD vector of doubles (several pairs at once, std::experimental::simd),
// without branches, and over the contact law (core/dem/contact_law.h), which gives the
// normal force and the tangential stiffness; the tangential history is the same for all
// laws. The force loop runs it on batches of touching pairs held as structure of arrays;
// contact_force<S, Law> below runs the very same code on one pair. Lanes do only exactly rounded IEEE operations (+, -, *, /, sqrt; the build turns contraction
// off), so a pair gets the same bits whichever lane, batch or path computes it
// (tests/dem/test_contact_batch.cpp), and results stay independent of the thread count.
#include <array>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "core/dem/contact_law.h"
#include "core/dem/lanes.h"
#include "core/dem/space.h"

namespace pileflow::dem {

// Candidates per batch: enough that the touching ones fill several vectors, whose square
// roots and divisions then overlap (bench/RESULTS.md: 32 was 5-7 % slower, 256 no faster).
inline constexpr std::uint32_t kContactBatch = 128;
static_assert(kContactBatch % Lanes::size() == 0, "a batch is a whole number of SIMD vectors");

// The tangential spring after this step's increment, projection and Coulomb cap, from its
// components before the projection (u), the normal n and the normal force. SPEC §3: the
// spring is projected into the tangent plane keeping its length; if k_t |u| >= mu |F_n|
// the contact slides and u is rescaled to length mu |F_n| / k_t. Both rescales are one
// factor sqrt(kept² / |u_projected|²) with kept = |u| or the cap length. k_t is one double
// (the linear law) or one per pair (K = T).
template <class T, class K>
[[gnu::always_inline]] inline T spring_factor(const T& length2, const T& projected2, const T& normal_force,
                                              const K& kt, double friction) {
  using std::sqrt;
  T cap_length;  // mu |F_n| / k_t; k_t = 0: no tangential force at all
  if constexpr (std::is_same_v<K, double>) {
    const double friction_over_kt = kt > 0.0 ? friction / kt : 0.0;
    cap_length = friction_over_kt * magnitude(normal_force);
  } else {
    const auto positive = kt > 0.0;
    cap_length = choose(positive, friction / choose(positive, kt, T(1.0)), T(0.0)) * magnitude(normal_force);
  }
  const T cap = friction * magnitude(normal_force);  // mu |F_n|
  const T kept2 = choose((kt * kt) * length2 >= cap * cap, cap_length * cap_length, length2);
  const auto projected = projected2 > 0.0;
  const T ratio = kept2 / choose(projected, projected2, T(1.0));
  // Nothing left after the projection (u along n): the spring stays the projected zero.
  return choose(projected, sqrt(ratio), T(1.0));
}

// One planar pair (or a vector of them). In: r = x_i - x_j (x, z), |r|², (d_i + d_j)/2,
// v_i - v_j, the spin lever (d_i/2) w_i + (d_j/2) w_j (y component), the spring (x, z).
// `pair`: the law's constants of this pair. Out: the spring, the force on i, (n x F_t)_y and
// the overlap.
template <class T, class Law>
struct PlanarContact {
  T rx, rz, dist2, reach, vx, vz, lever, ux, uz;
  std::array<T, Law::kPairConstants> pair;
  T fx, fz, nxf, overlap;

  [[gnu::always_inline]] void evaluate(const Law& law, double dt) {
    using std::sqrt;
    const T dist = sqrt(dist2);
    const T inv = 1.0 / dist;
    const T nx = rx * inv, nz = rz * inv;
    overlap = reach - dist;
    const T normal_speed = vx * nx + vz * nz;
    const auto [normal_force, kt] = law.respond(overlap, normal_speed, pair);
    // v_t = v - v_n n - (lever e_y) x n, with (s e_y) x n = (s n_z, -s n_x).
    const T tx = (vx - normal_speed * nx) - lever * nz;
    const T tz = (vz - normal_speed * nz) + lever * nx;
    const T sx = ux + tx * dt, sz = uz + tz * dt;  // stick: u += v_t dt
    const T length2 = sx * sx + sz * sz;
    const T along = sx * nx + sz * nz;
    const T px = sx - along * nx, pz = sz - along * nz;
    const T factor = spring_factor(length2, px * px + pz * pz, normal_force, kt, law.friction);
    ux = px * factor;
    uz = pz * factor;
    const T ftx = -kt * ux, ftz = -kt * uz;
    fx = normal_force * nx + ftx;
    fz = normal_force * nz + ftz;
    nxf = nz * ftx - nx * ftz;  // (n x F_t)_y
  }
};

// One spatial pair (or a vector of them); the same with three components and a spin
// lever vector, n x F_t a vector.
template <class T, class Law>
struct SpatialContact {
  T rx, ry, rz, dist2, reach, vx, vy, vz, lx, ly, lz, ux, uy, uz;
  std::array<T, Law::kPairConstants> pair;
  T fx, fy, fz, tx, ty, tz, overlap;

  [[gnu::always_inline]] void evaluate(const Law& law, double dt) {
    using std::sqrt;
    const T dist = sqrt(dist2);
    const T inv = 1.0 / dist;
    const T nx = rx * inv, ny = ry * inv, nz = rz * inv;
    overlap = reach - dist;
    const T normal_speed = vx * nx + vy * ny + vz * nz;
    const auto [normal_force, kt] = law.respond(overlap, normal_speed, pair);
    // v_t = v - v_n n - lever x n
    const T wx = (vx - normal_speed * nx) - (ly * nz - lz * ny);
    const T wy = (vy - normal_speed * ny) - (lz * nx - lx * nz);
    const T wz = (vz - normal_speed * nz) - (lx * ny - ly * nx);
    const T sx = ux + wx * dt, sy = uy + wy * dt, sz = uz + wz * dt;
    const T length2 = sx * sx + sy * sy + sz * sz;
    const T along = sx * nx + sy * ny + sz * nz;
    const T px = sx - along * nx, py = sy - along * ny, pz = sz - along * nz;
    const T factor = spring_factor(length2, px * px + py * py + pz * pz, normal_force, kt, law.friction);
    ux = px * factor;
    uy = py * factor;
    uz = pz * factor;
    const T ftx = -kt * ux, fty = -kt * uy, ftz = -kt * uz;
    fx = normal_force * nx + ftx;
    fy = normal_force * ny + fty;
    fz = normal_force * nz + ftz;
    tx = ny * ftz - nz * fty;
    ty = nz * ftx - nx * ftz;
    tz = nx * fty - ny * ftx;
  }
};

// One pair in space S through the same code (the reference the batches are tested against).
// Advances `spring` by one step dt; returns the force on i and n x F_t. `pair` holds the
// law's constants of this pair (Law::pair_constants).
template <class S>
struct PairForce {
  typename S::Vector force_on_i;
  typename S::Spin normal_cross_tangential;
  double overlap;
};
template <class S, class Law>
PairForce<S> contact_force(const typename S::Vector& r_ij, double contact_distance,
                           const typename S::Vector& relative_velocity, const typename S::Spin& spin_lever,
                           typename S::Vector& spring, const Law& law,
                           const std::array<double, Law::kPairConstants>& pair, double dt) {
  if constexpr (S::dimension == 2) {
    PlanarContact<double, Law> c{r_ij.x, r_ij.z, dot(r_ij, r_ij), contact_distance, relative_velocity.x,
                                 relative_velocity.z, spin_lever, spring.x, spring.z, pair, 0, 0, 0, 0};
    c.evaluate(law, dt);
    spring = {c.ux, c.uz};
    return {{c.fx, c.fz}, c.nxf, c.overlap};
  } else {
    SpatialContact<double, Law> c{r_ij.x, r_ij.y, r_ij.z, dot(r_ij, r_ij), contact_distance, relative_velocity.x,
                                  relative_velocity.y, relative_velocity.z, spin_lever.x, spin_lever.y, spin_lever.z,
                                  spring.x, spring.y, spring.z, pair, 0, 0, 0, 0, 0, 0, 0};
    c.evaluate(law, dt);
    spring = {c.ux, c.uy, c.uz};
    return {{c.fx, c.fy, c.fz}, {c.tx, c.ty, c.tz}, c.overlap};
  }
}

// A batch of touching pairs as structure of arrays, one array per member of the pair
// record above; evaluated a SIMD vector at a time. Lanes past `count` are padded with a
// harmless pair (unit distance, zero reach, pair constants 1) so whole vectors can be
// computed.
struct alignas(64) BatchColumn {
  double v[kContactBatch];
  double& operator[](std::uint32_t k) { return v[k]; }
  double operator[](std::uint32_t k) const { return v[k]; }
  Lanes load(std::uint32_t k) const { return Lanes(v + k, stdx::vector_aligned); }
  void store(std::uint32_t k, const Lanes& x) { x.copy_to(v + k, stdx::vector_aligned); }
};

template <std::size_t N>
std::array<Lanes, N> load_columns(const std::array<BatchColumn, N>& columns, std::uint32_t k) {
  std::array<Lanes, N> out;
  for (std::size_t c = 0; c < N; ++c) out[c] = columns[c].load(k);
  return out;
}

template <int Dimension, class Law>
struct ContactBatch;

template <class Law>
struct ContactBatch<2, Law> {
  BatchColumn rx, rz, dist2, reach, vx, vz, lever, ux, uz;
  std::array<BatchColumn, Law::kPairConstants> pair;
  BatchColumn fx, fz, nxf, overlap;

  void evaluate(std::uint32_t count, const Law& law, double dt) {
    const auto end = (count + Lanes::size() - 1) / Lanes::size() * Lanes::size();
    for (std::uint32_t k = count; k < end; ++k) {
      rx[k] = 1.0, rz[k] = 0.0, dist2[k] = 1.0, reach[k] = 0.0, vx[k] = vz[k] = lever[k] = ux[k] = uz[k] = 0.0;
      for (auto& column : pair) column[k] = 1.0;
    }
    for (std::uint32_t k = 0; k < end; k += Lanes::size()) {
      PlanarContact<Lanes, Law> c{rx.load(k), rz.load(k), dist2.load(k), reach.load(k), vx.load(k),
                                  vz.load(k), lever.load(k), ux.load(k), uz.load(k), load_columns(pair, k),
                                  {}, {}, {}, {}};
      c.evaluate(law, dt);
      ux.store(k, c.ux);
      uz.store(k, c.uz);
      fx.store(k, c.fx);
      fz.store(k, c.fz);
      nxf.store(k, c.nxf);
      overlap.store(k, c.overlap);
    }
  }
};

template <class Law>
struct ContactBatch<3, Law> {
  BatchColumn rx, ry, rz, dist2, reach, vx, vy, vz, lx, ly, lz, ux, uy, uz;
  std::array<BatchColumn, Law::kPairConstants> pair;
  BatchColumn fx, fy, fz, tx, ty, tz, overlap;

  void evaluate(std::uint32_t count, const Law& law, double dt) {
    const auto end = (count + Lanes::size() - 1) / Lanes::size() * Lanes::size();
    for (std::uint32_t k = count; k < end; ++k) {
      rx[k] = 1.0, ry[k] = rz[k] = 0.0, dist2[k] = 1.0, reach[k] = 0.0;
      vx[k] = vy[k] = vz[k] = lx[k] = ly[k] = lz[k] = ux[k] = uy[k] = uz[k] = 0.0;
      for (auto& column : pair) column[k] = 1.0;
    }
    for (std::uint32_t k = 0; k < end; k += Lanes::size()) {
      SpatialContact<Lanes, Law> c{rx.load(k), ry.load(k), rz.load(k), dist2.load(k), reach.load(k),
                                   vx.load(k), vy.load(k), vz.load(k), lx.load(k), ly.load(k),
                                   lz.load(k), ux.load(k), uy.load(k), uz.load(k), load_columns(pair, k),
                                   {}, {}, {}, {}, {}, {}, {}};
      c.evaluate(law, dt);
      ux.store(k, c.ux);
      uy.store(k, c.uy);
      uz.store(k, c.uz);
      fx.store(k, c.fx);
      fy.store(k, c.fy);
      fz.store(k, c.fz);
      tx.store(k, c.tx);
      ty.store(k, c.ty);
      tz.store(k, c.tz);
      overlap.store(k, c.overlap);
    }
  }
};

// The batch type of each space and law.
template <class S, class Law>
using ContactBatchOf = ContactBatch<S::dimension, Law>;

}  // namespace pileflow::dem
