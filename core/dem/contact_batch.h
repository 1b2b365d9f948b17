#pragma once
// The contact law of SPEC §3 written once over a number type T that is either one double
// (one pair) or a SIMD vector of doubles (several pairs at once, std::experimental::simd),
// without branches. The force loop runs it on batches of touching pairs held as structure
// of arrays; contact_force<S> in contact_law.h runs the very same code on one pair. Lanes
// do only exactly rounded IEEE operations (+, -, *, /, sqrt; the build turns contraction
// off), so a pair gets the same bits whichever lane, batch or path computes it
// (tests/dem/test_contact_batch.cpp), and results stay independent of the thread count.
#include <cmath>
#include <cstdint>
#include <experimental/simd>
#include <type_traits>

#include "core/dem/contact_law.h"
#include "core/dem/space.h"

namespace pileflow::dem {

namespace stdx = std::experimental;
using Lanes = stdx::native_simd<double>;

inline constexpr std::uint32_t kContactBatch = 32;
static_assert(kContactBatch % Lanes::size() == 0, "a batch is a whole number of SIMD vectors");

inline double choose(bool mask, double a, double b) { return mask ? a : b; }
template <class Abi>
stdx::simd<double, Abi> choose(const stdx::simd_mask<double, Abi>& mask, const stdx::simd<double, Abi>& a,
                               stdx::simd<double, Abi> b) {
  stdx::where(mask, b) = a;
  return b;
}
inline double magnitude(double a) { return std::fabs(a); }
template <class Abi>
stdx::simd<double, Abi> magnitude(const stdx::simd<double, Abi>& a) {
  return stdx::abs(a);
}

// The tangential spring after this step's increment, projection and Coulomb cap, from its
// components before the projection (u), the normal n and the normal force. SPEC §3: the
// spring is projected into the tangent plane keeping its length; if k_t |u| >= mu |F_n|
// the contact slides and u is rescaled to length mu |F_n| / k_t. Both rescales are one
// factor sqrt(kept² / |u_projected|²) with kept = |u| or the cap length.
template <class T>
[[gnu::always_inline]] inline T spring_factor(const T& length2, const T& projected2, const T& normal_force, const ContactLaw& law) {
  using std::sqrt;
  const double kt = law.tangential_stiffness;
  const double friction_over_kt = kt > 0.0 ? law.friction / kt : 0.0;  // k_t = 0: no tangential force at all
  const T cap = law.friction * magnitude(normal_force);                // mu |F_n|
  const T cap_length = friction_over_kt * magnitude(normal_force);     // mu |F_n| / k_t
  const T kept2 = choose((kt * kt) * length2 >= cap * cap, cap_length * cap_length, length2);
  const auto projected = projected2 > 0.0;
  const T ratio = kept2 / choose(projected, projected2, T(1.0));
  // Nothing left after the projection (u along n): the spring stays the projected zero.
  return choose(projected, sqrt(ratio), T(1.0));
}

// One planar pair (or a vector of them). In: r = x_i - x_j (x, z), |r|², (d_i + d_j)/2,
// v_i - v_j, the spin lever (d_i/2) w_i + (d_j/2) w_j (y component), the spring (x, z).
// Out: the spring, the force on i, (n x F_t)_y and the overlap.
template <class T>
struct PlanarContact {
  T rx, rz, dist2, reach, vx, vz, lever, ux, uz;
  T fx, fz, nxf, overlap;

  void evaluate(const ContactLaw& law, double dt) {
    using std::sqrt;
    const T dist = sqrt(dist2);
    const T inv = 1.0 / dist;
    const T nx = rx * inv, nz = rz * inv;
    overlap = reach - dist;
    const T normal_speed = vx * nx + vz * nz;
    // F_n = k_n delta - eta_n v_n, unclipped (SPEC §3).
    const T normal_force = law.normal_stiffness * overlap - law.normal_damping * normal_speed;
    // v_t = v - v_n n - (lever e_y) x n, with (s e_y) x n = (s n_z, -s n_x).
    const T tx = (vx - normal_speed * nx) - lever * nz;
    const T tz = (vz - normal_speed * nz) + lever * nx;
    const T sx = ux + tx * dt, sz = uz + tz * dt;  // stick: u += v_t dt
    const T length2 = sx * sx + sz * sz;
    const T along = sx * nx + sz * nz;
    const T px = sx - along * nx, pz = sz - along * nz;
    const T factor = spring_factor(length2, px * px + pz * pz, normal_force, law);
    ux = px * factor;
    uz = pz * factor;
    const T ftx = -law.tangential_stiffness * ux, ftz = -law.tangential_stiffness * uz;
    fx = normal_force * nx + ftx;
    fz = normal_force * nz + ftz;
    nxf = nz * ftx - nx * ftz;  // (n x F_t)_y
  }
};

// One spatial pair (or a vector of them); the same with three components and a spin
// lever vector, n x F_t a vector.
template <class T>
struct SpatialContact {
  T rx, ry, rz, dist2, reach, vx, vy, vz, lx, ly, lz, ux, uy, uz;
  T fx, fy, fz, tx, ty, tz, overlap;

  void evaluate(const ContactLaw& law, double dt) {
    using std::sqrt;
    const T dist = sqrt(dist2);
    const T inv = 1.0 / dist;
    const T nx = rx * inv, ny = ry * inv, nz = rz * inv;
    overlap = reach - dist;
    const T normal_speed = vx * nx + vy * ny + vz * nz;
    const T normal_force = law.normal_stiffness * overlap - law.normal_damping * normal_speed;
    // v_t = v - v_n n - lever x n
    const T wx = (vx - normal_speed * nx) - (ly * nz - lz * ny);
    const T wy = (vy - normal_speed * ny) - (lz * nx - lx * nz);
    const T wz = (vz - normal_speed * nz) - (lx * ny - ly * nx);
    const T sx = ux + wx * dt, sy = uy + wy * dt, sz = uz + wz * dt;
    const T length2 = sx * sx + sy * sy + sz * sz;
    const T along = sx * nx + sy * ny + sz * nz;
    const T px = sx - along * nx, py = sy - along * ny, pz = sz - along * nz;
    const T factor = spring_factor(length2, px * px + py * py + pz * pz, normal_force, law);
    ux = px * factor;
    uy = py * factor;
    uz = pz * factor;
    const T ftx = -law.tangential_stiffness * ux, fty = -law.tangential_stiffness * uy,
            ftz = -law.tangential_stiffness * uz;
    fx = normal_force * nx + ftx;
    fy = normal_force * ny + fty;
    fz = normal_force * nz + ftz;
    tx = ny * ftz - nz * fty;
    ty = nz * ftx - nx * ftz;
    tz = nx * fty - ny * ftx;
  }
};

// One pair in space S through the same code (the reference the batches are tested against).
// Advances `spring` by one step dt; returns the force on i and n x F_t.
template <class S>
struct PairForce {
  typename S::Vector force_on_i;
  typename S::Spin normal_cross_tangential;
  double overlap;
};
template <class S>
PairForce<S> contact_force(const typename S::Vector& r_ij, double contact_distance,
                           const typename S::Vector& relative_velocity, const typename S::Spin& spin_lever,
                           typename S::Vector& spring, const ContactLaw& law, double dt) {
  if constexpr (S::dimension == 2) {
    PlanarContact<double> c{r_ij.x, r_ij.z, dot(r_ij, r_ij), contact_distance, relative_velocity.x,
                            relative_velocity.z, spin_lever, spring.x, spring.z, 0, 0, 0, 0};
    c.evaluate(law, dt);
    spring = {c.ux, c.uz};
    return {{c.fx, c.fz}, c.nxf, c.overlap};
  } else {
    SpatialContact<double> c{r_ij.x, r_ij.y, r_ij.z, dot(r_ij, r_ij), contact_distance, relative_velocity.x,
                             relative_velocity.y, relative_velocity.z, spin_lever.x, spin_lever.y, spin_lever.z,
                             spring.x, spring.y, spring.z, 0, 0, 0, 0, 0, 0, 0};
    c.evaluate(law, dt);
    spring = {c.ux, c.uy, c.uz};
    return {{c.fx, c.fy, c.fz}, {c.tx, c.ty, c.tz}, c.overlap};
  }
}

// A batch of touching pairs as structure of arrays, one array per member of the pair
// record above; evaluated a SIMD vector at a time. Lanes past `count` are padded with a
// harmless pair (unit distance, zero reach) so whole vectors can be computed.
template <template <class> class Contact>
struct ContactBatch;

#define PILEFLOW_BATCH_FIELD(name) alignas(64) double name[kContactBatch];

template <>
struct ContactBatch<PlanarContact> {
  PILEFLOW_BATCH_FIELD(rx) PILEFLOW_BATCH_FIELD(rz) PILEFLOW_BATCH_FIELD(dist2) PILEFLOW_BATCH_FIELD(reach)
  PILEFLOW_BATCH_FIELD(vx) PILEFLOW_BATCH_FIELD(vz) PILEFLOW_BATCH_FIELD(lever)
  PILEFLOW_BATCH_FIELD(ux) PILEFLOW_BATCH_FIELD(uz)
  PILEFLOW_BATCH_FIELD(fx) PILEFLOW_BATCH_FIELD(fz) PILEFLOW_BATCH_FIELD(nxf) PILEFLOW_BATCH_FIELD(overlap)

  void evaluate(std::uint32_t count, const ContactLaw& law, double dt) {
    const auto end = (count + Lanes::size() - 1) / Lanes::size() * Lanes::size();
    for (std::uint32_t k = count; k < end; ++k) {
      rx[k] = 1.0, rz[k] = 0.0, dist2[k] = 1.0, reach[k] = 0.0, vx[k] = vz[k] = lever[k] = ux[k] = uz[k] = 0.0;
    }
    constexpr auto a = stdx::vector_aligned;
    for (std::uint32_t k = 0; k < end; k += Lanes::size()) {
      PlanarContact<Lanes> c{Lanes(rx + k, a), Lanes(rz + k, a), Lanes(dist2 + k, a), Lanes(reach + k, a),
                             Lanes(vx + k, a), Lanes(vz + k, a), Lanes(lever + k, a), Lanes(ux + k, a),
                             Lanes(uz + k, a), {}, {}, {}, {}};
      c.evaluate(law, dt);
      c.ux.copy_to(ux + k, a);
      c.uz.copy_to(uz + k, a);
      c.fx.copy_to(fx + k, a);
      c.fz.copy_to(fz + k, a);
      c.nxf.copy_to(nxf + k, a);
      c.overlap.copy_to(overlap + k, a);
    }
  }
};

template <>
struct ContactBatch<SpatialContact> {
  PILEFLOW_BATCH_FIELD(rx) PILEFLOW_BATCH_FIELD(ry) PILEFLOW_BATCH_FIELD(rz) PILEFLOW_BATCH_FIELD(dist2)
  PILEFLOW_BATCH_FIELD(reach) PILEFLOW_BATCH_FIELD(vx) PILEFLOW_BATCH_FIELD(vy) PILEFLOW_BATCH_FIELD(vz)
  PILEFLOW_BATCH_FIELD(lx) PILEFLOW_BATCH_FIELD(ly) PILEFLOW_BATCH_FIELD(lz)
  PILEFLOW_BATCH_FIELD(ux) PILEFLOW_BATCH_FIELD(uy) PILEFLOW_BATCH_FIELD(uz)
  PILEFLOW_BATCH_FIELD(fx) PILEFLOW_BATCH_FIELD(fy) PILEFLOW_BATCH_FIELD(fz)
  PILEFLOW_BATCH_FIELD(tx) PILEFLOW_BATCH_FIELD(ty) PILEFLOW_BATCH_FIELD(tz) PILEFLOW_BATCH_FIELD(overlap)

  void evaluate(std::uint32_t count, const ContactLaw& law, double dt) {
    const auto end = (count + Lanes::size() - 1) / Lanes::size() * Lanes::size();
    for (std::uint32_t k = count; k < end; ++k) {
      rx[k] = 1.0, ry[k] = rz[k] = 0.0, dist2[k] = 1.0, reach[k] = 0.0;
      vx[k] = vy[k] = vz[k] = lx[k] = ly[k] = lz[k] = ux[k] = uy[k] = uz[k] = 0.0;
    }
    constexpr auto a = stdx::vector_aligned;
    for (std::uint32_t k = 0; k < end; k += Lanes::size()) {
      SpatialContact<Lanes> c{Lanes(rx + k, a), Lanes(ry + k, a), Lanes(rz + k, a), Lanes(dist2 + k, a),
                              Lanes(reach + k, a), Lanes(vx + k, a), Lanes(vy + k, a), Lanes(vz + k, a),
                              Lanes(lx + k, a), Lanes(ly + k, a), Lanes(lz + k, a), Lanes(ux + k, a),
                              Lanes(uy + k, a), Lanes(uz + k, a), {}, {}, {}, {}, {}, {}, {}};
      c.evaluate(law, dt);
      c.ux.copy_to(ux + k, a);
      c.uy.copy_to(uy + k, a);
      c.uz.copy_to(uz + k, a);
      c.fx.copy_to(fx + k, a);
      c.fy.copy_to(fy + k, a);
      c.fz.copy_to(fz + k, a);
      c.tx.copy_to(tx + k, a);
      c.ty.copy_to(ty + k, a);
      c.tz.copy_to(tz + k, a);
      c.overlap.copy_to(overlap + k, a);
    }
  }
};

#undef PILEFLOW_BATCH_FIELD

// The batch type of each space.
template <class S>
using ContactBatchOf = std::conditional_t<S::dimension == 2, ContactBatch<PlanarContact>, ContactBatch<SpatialContact>>;

}  // namespace pileflow::dem
