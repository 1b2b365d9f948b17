#include "core/dem/world.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/dem/blowup.h"
#include "core/job/spec.h"

namespace pileflow::dem {

World::World(const WorldConfig& config, int threads) : config_(config) { set_threads(threads); }

double World::grain_mass(double d) const {
  return config_.dimension == 2 ? d * d : d * d * d;
}
double World::grain_inertia(double d) const {
  // Disk m d^2/8, sphere m d^2/10 (SPEC §2).
  return grain_mass(d) * d * d / (config_.dimension == 2 ? 8.0 : 10.0);
}
double World::grain_volume(double d) const {
  const double pi = std::numbers::pi;
  return config_.dimension == 2 ? pi * d * d / 4.0 : pi * d * d * d / 6.0;
}

std::uint64_t World::add_grain(const Vec3& position, const Vec3& velocity, const Vec3& spin,
                               double diameter, GrainKind kind) {
  const std::uint64_t grain_id = next_id_++;
  Vec3 x = position, v = velocity, w = spin;
  if (config_.dimension == 2) {
    x.y = 0.0;
    v.y = 0.0;
    w.x = 0.0;
    w.z = 0.0;
  }
  const bool fixed = kind == GrainKind::floor;
  if (fixed) w = {};
  grains_.push_back(grain_id, kind, x, v, w, diameter, fixed ? 0.0 : 1.0 / grain_mass(diameter),
                    fixed ? 0.0 : 1.0 / grain_inertia(diameter));
  rebuild_requested_ = true;
  prepared_ = false;
  return grain_id;
}

std::size_t World::free_grain_count() const {
  return static_cast<std::size_t>(
      std::count(grains_.kind.begin(), grains_.kind.end(), GrainKind::free));
}

void World::remove_grain(std::uint64_t grain_id) {
  pending_removal_.push_back(grain_id);
  rebuild_requested_ = true;
}

void World::set_time(double t) {
  time_origin_ = t - static_cast<double>(steps_) * config_.dt;
  prepared_ = false;
}

void World::prepare() {
  move_floor(time());
  rebuild_neighbours();
  // The first evaluation gives the forces at the current time; springs do not advance.
  compute_forces(0.0);
  prepared_ = true;
}

void World::move_floor(double t) {
  const double z_b = config_.floor.height(t);
  const double v_b = config_.floor.velocity(t);
  const std::size_t n = grains_.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (grains_.kind[i] != GrainKind::floor) continue;
    grains_.position[i].z = grains_.floor_base_z[i] + z_b;
    grains_.velocity[i] = {0.0, 0.0, v_b};
  }
}

void World::kick(double half_dt) {
  const std::size_t n = grains_.size();
  Vec3* v = grains_.velocity.data();
  Vec3* w = grains_.spin.data();
  const Vec3* f = grains_.force.data();
  const Vec3* t = grains_.torque.data();
  const double* inv_m = grains_.inverse_mass.data();
  const double* inv_i = grains_.inverse_inertia.data();
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(n))
  for (std::size_t i = 0; i < n; ++i) {
    // Floor grains have zero inverse mass and inertia: their velocity is prescribed.
    if (inv_m[i] == 0.0) continue;
    v[i] += (half_dt * inv_m[i]) * f[i];
    w[i] += (half_dt * inv_i[i]) * t[i];
  }
}

void World::drift_and_measure() {
  const std::size_t n = grains_.size();
  Vec3* x = grains_.position.data();
  const Vec3* v = grains_.velocity.data();
  const Vec3* ref = reference_position_.data();
  const double* inv_m = grains_.inverse_mass.data();
  const double dt = config_.dt;
  double max_d2 = 0.0;
  bool finite = true;
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(n)) reduction(max : max_d2) reduction(&& : finite)
  for (std::size_t i = 0; i < n; ++i) {
    if (inv_m[i] == 0.0) continue;
    x[i] += dt * v[i];
    const Vec3 moved = x[i] - ref[i];
    const double d2 = dot(moved, moved);
    finite = finite && std::isfinite(d2) && std::isfinite(dot(v[i], v[i]));
    max_d2 = std::max(max_d2, d2);
  }
  if (!finite) check_finite();
  max_free_displacement_ = std::sqrt(max_d2);
}

void World::step() {
  if (!prepared_) prepare();
  const double dt = config_.dt;
  // Velocity Verlet (SPEC §4): half kick, drift, forces at the new positions, half kick.
  kick(0.5 * dt);
  drift_and_measure();
  ++steps_;
  const double t = time();
  move_floor(t);
  // Floor grains move at most max_excursion from where the list was built.
  max_floor_displacement_ = config_.floor.max_excursion();
  const double worst_pair_approach =
      max_free_displacement_ + std::max(max_free_displacement_, max_floor_displacement_);
  if (rebuild_requested_ || worst_pair_approach >= config_.skin) rebuild_neighbours();
  compute_forces(dt);
  kick(0.5 * dt);
}

void World::advance_to(double t_end) {
  while (time() < t_end) step();
}

void World::compute_forces(double history_dt) {
  const std::size_t pairs = contacts_.size();
  const Vec3* x = grains_.position.data();
  const Vec3* v = grains_.velocity.data();
  const Vec3* w = grains_.spin.data();
  const double* d = grains_.diameter.data();
  const std::uint32_t* first = contacts_.first.data();
  const std::uint32_t* second = contacts_.second.data();
  Vec3* spring = contacts_.spring.data();
  Vec3* pair_force = contacts_.force.data();
  Vec3* pair_nxf = contacts_.normal_cross_tangential.data();
  const ContactLaw law = config_.law;
  const double dt = history_dt;
  double worst_overlap = 0.0;

  // Stage: contacts. Each pair on its own; history lives in spring[p].
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(pairs)) reduction(max : worst_overlap)
  for (std::size_t p = 0; p < pairs; ++p) {
    const std::uint32_t i = first[p], j = second[p];
    const Vec3 r_ij = x[i] - x[j];
    const double contact_distance = 0.5 * (d[i] + d[j]);
    const double dist2 = dot(r_ij, r_ij);
    if (dist2 > contact_distance * contact_distance) {
      // Separated: the contact's history is deleted (SPEC §3).
      spring[p] = {};
      pair_force[p] = {};
      pair_nxf[p] = {};
      continue;
    }
    const double dist = std::sqrt(dist2);
    ContactGeometry g;
    g.normal = r_ij * (1.0 / dist);
    g.overlap = contact_distance - dist;
    g.relative_velocity = v[i] - v[j];
    g.spin_lever = (0.5 * d[i]) * w[i] + (0.5 * d[j]) * w[j];
    const ContactForce cf = contact_force(g, spring[p], law, dt);
    pair_force[p] = cf.force_on_i;
    pair_nxf[p] = cf.normal_cross_tangential;
    worst_overlap = std::max(worst_overlap, g.overlap / std::min(d[i], d[j]));
  }
  if (!(worst_overlap <= config_.max_overlap_fraction)) report_overlap();

  // Stage: forces. Each grain sums its pair ends in pair order.
  const std::size_t n = grains_.size();
  const std::uint32_t* offset = contacts_.grain_offset.data();
  const std::uint32_t* entries = contacts_.grain_entries.data();
  const double* inv_m = grains_.inverse_mass.data();
  Vec3* f = grains_.force.data();
  Vec3* t = grains_.torque.data();
  const double gravity = config_.gravity;
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(n))
  for (std::size_t i = 0; i < n; ++i) {
    if (inv_m[i] == 0.0) continue;
    Vec3 force{0.0, 0.0, -gravity / inv_m[i]};
    Vec3 nxf_sum{};
    for (std::uint32_t e = offset[i]; e < offset[i + 1]; ++e) {
      const std::uint32_t p = entries[e] >> 1;
      if (entries[e] & 1U) {
        force -= pair_force[p];
      } else {
        force += pair_force[p];
      }
      nxf_sum += pair_nxf[p];
    }
    f[i] = force;
    // T_k = -(d_k/2) n x F_t for both grains of a pair (SPEC §3).
    t[i] = (-0.5 * d[i]) * nxf_sum;
  }
}

void World::check_finite() const {
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    const Vec3& x = grains_.position[i];
    const Vec3& v = grains_.velocity[i];
    if (!std::isfinite(dot(x, x))) throw BlowUp(steps_, time(), grains_.id[i], "position is not finite");
    if (!std::isfinite(dot(v, v))) throw BlowUp(steps_, time(), grains_.id[i], "velocity is not finite");
  }
  throw BlowUp(steps_, time(), 0, "non-finite value");
}

void World::report_overlap() const {
  for (std::size_t p = 0; p < contacts_.size(); ++p) {
    const auto i = contacts_.first[p], j = contacts_.second[p];
    const Vec3 r = grains_.position[i] - grains_.position[j];
    const double dist = norm(r);
    const double overlap = 0.5 * (grains_.diameter[i] + grains_.diameter[j]) - dist;
    const double fraction = overlap / std::min(grains_.diameter[i], grains_.diameter[j]);
    if (!(fraction <= config_.max_overlap_fraction)) {
      throw BlowUp(steps_, time(), grains_.id[i],
                   "overlap " + std::to_string(fraction) + " of the smaller diameter with grain " +
                       std::to_string(grains_.id[j]) + " exceeds the limit " +
                       std::to_string(config_.max_overlap_fraction));
    }
  }
  throw BlowUp(steps_, time(), 0, "overlap is not finite");
}

Energies World::energies() const {
  Energies e;
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    if (grains_.kind[i] != GrainKind::free) continue;
    const double m = 1.0 / grains_.inverse_mass[i];
    const double inertia = 1.0 / grains_.inverse_inertia[i];
    e.kinetic += 0.5 * m * dot(grains_.velocity[i], grains_.velocity[i]);
    e.rotational += 0.5 * inertia * dot(grains_.spin[i], grains_.spin[i]);
    e.potential += m * config_.gravity * grains_.position[i].z;
  }
  for (std::size_t p = 0; p < contacts_.size(); ++p) {
    const auto i = contacts_.first[p], j = contacts_.second[p];
    const double overlap =
        0.5 * (grains_.diameter[i] + grains_.diameter[j]) - norm(grains_.position[i] - grains_.position[j]);
    if (overlap < 0.0) continue;
    ++e.contacts;
    const Vec3& u = contacts_.spring[p];
    e.elastic += 0.5 * config_.law.normal_stiffness * overlap * overlap +
                 0.5 * config_.law.tangential_stiffness * dot(u, u);
  }
  return e;
}

double World::kinetic_energy_per_free_grain() const {
  double kinetic = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    if (grains_.kind[i] != GrainKind::free) continue;
    kinetic += 0.5 * dot(grains_.velocity[i], grains_.velocity[i]) / grains_.inverse_mass[i];
    ++count;
  }
  return count ? kinetic / static_cast<double>(count) : 0.0;
}

std::string World::state_hash() const {
  std::uint64_t h = job::fnv1a64(&steps_, sizeof steps_);
  const double t = time();
  h = job::fnv1a64(&t, sizeof t, h);
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    h = job::fnv1a64(&grains_.id[i], sizeof(std::uint64_t), h);
    h = job::fnv1a64(&grains_.position[i], sizeof(Vec3), h);
    h = job::fnv1a64(&grains_.velocity[i], sizeof(Vec3), h);
    h = job::fnv1a64(&grains_.spin[i], sizeof(Vec3), h);
  }
  for (std::size_t p = 0; p < contacts_.size(); ++p) {
    h = job::fnv1a64(&contacts_.spring[p], sizeof(Vec3), h);
  }
  return job::hex64(h);
}

}  // namespace pileflow::dem
