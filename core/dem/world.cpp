#include "core/dem/world.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <numbers>
#include <omp.h>
#include <stdexcept>
#include <thread>
#include <type_traits>

#include "core/dem/blowup.h"
#include "core/dem/contact_batch.h"
#include "core/util/hash.h"

namespace pileflow::dem {

World::World(const WorldConfig& config, int threads) : config_(config) {
  set_threads(threads);
  const double angle = config.sector_angle;
  if (angle != 0.0) {
    if (config.dimension != 3) throw std::invalid_argument("a periodic sector needs a 3D world");
    if (!(angle > 0.0 && angle <= std::numbers::pi)) {
      throw std::invalid_argument("sector angle " + std::to_string(angle) + " rad is outside (0, pi]");
    }
  }
  if (!(config.post_radius >= 0.0) || !std::isfinite(config.post_radius)) {
    throw std::invalid_argument("post radius " + std::to_string(config.post_radius) + " must be finite and >= 0");
  }
  if (config.post_radius > 0.0 && config.dimension != 3) throw std::invalid_argument("a post needs a 3D world");
}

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
  leave_plane();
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
  finish_step();
  leave_plane();
  place_floor(time());
  rebuild_neighbours();
  // The first evaluation gives the forces at the current time; springs do not advance.
  const double* inv_m = grains_.inverse_mass.data();
  const bool post = config_.post_radius > 0.0;
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    grains_.force[i] = weight(inv_m[i]);
    grains_.torque[i] = {};
    // As every step starts its forces (kick_drift_and_measure).
    if (post && inv_m[i] != 0.0 && near_post(i)) grains_.force[i] += post_force(i);
  }
  compute_forces(0.0, Closing::torques);
  prepared_ = true;
}

void World::place_floor(double t) {
  leave_plane();
  const double z_b = config_.floor.height(t);
  const double v_b = config_.floor.velocity(t);
  const std::size_t n = grains_.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!follows_floor(grains_.kind[i])) continue;
    grains_.position[i].z = grains_.floor_base_z[i] + z_b;
    grains_.velocity[i] = {0.0, 0.0, v_b};
  }
}

namespace {

// The half kick v += (dt/2) F/m, w += (dt/2) T/I, given kick_v = (dt/2)/m and kick_w =
// (dt/2)/I: in space, and in the plane (x and z of v and F, y of w and T).
[[gnu::always_inline]] inline void half_kick(Vec3& v, Vec3& w, const Vec3& f, const Vec3& t, double kick_v,
                                             double kick_w) {
  v += kick_v * f;
  w += kick_w * t;
}
[[gnu::always_inline]] inline void half_kick(Vec2& v, double& w, const Vec2& f, double t, double kick_v,
                                             double kick_w) {
  v.x += kick_v * f.x;
  v.z += kick_v * f.z;
  w += kick_w * t;
}

// The torque of a grain of diameter d from its summed n x F_t, T = -(d/2) n x F_t (SPEC
// §3); in the plane only the y component is not zero.
[[gnu::always_inline]] inline void torque_from_sum(Vec3& t, double d) { t = (-0.5 * d) * t; }
[[gnu::always_inline]] inline void torque_from_sum(double& t, double d) { t = (-0.5 * d) * t; }

// The end of a step for a grain: its torque from the summed n x F_t, then (a movable
// grain, kick given) the closing half kick.
template <class Vector, class Spin>
[[gnu::always_inline]] inline void close_step(Vector& v, Spin& w, const Vector& f, Spin& t, double d, bool kick,
                                              double kick_v, double kick_w) {
  torque_from_sum(t, d);
  if (kick) half_kick(v, w, f, t, kick_v, kick_w);
}

// a where mask is all ones, b where it is zero: a select on the bits (the compiler turns a
// plain ?: on stored values back into a branch, which stops it vectorising the loop).
[[gnu::always_inline]] inline double pick(std::int64_t mask, double a, double b) {
  return std::bit_cast<double>((mask & std::bit_cast<std::int64_t>(a)) | (~mask & std::bit_cast<std::int64_t>(b)));
}

// kick_drift_grains in the plane: the same operations on each grain, without a branch,
// so that the compiler does several grains at once (a 2D world has no images; its floor
// grains, of zero inverse mass and inertia, are placed by select instead of a branch, and
// the weight in the plane copy is zero for them). The largest squared displacement is
// kept as bits: for doubles >= 0 their order is that of the numbers (a NaN is caught by
// the finiteness test, and then the largest does not matter). In space the same form was
// slower (bench/RESULTS.md): there the grains' vectors have three components.
template <bool Closing>
void kick_drift_plane(std::size_t begin, std::size_t end, double half_dt, double dt, double z_b, double v_b,
                      Vec2* __restrict x, Vec2* __restrict v, double* __restrict w, Vec2* __restrict f,
                      double* __restrict torque, const Vec2* __restrict ref, const double* __restrict weight,
                      const double* __restrict inv_m, const double* __restrict inv_i,
                      const double* __restrict floor_base_z, const double* __restrict diameter,
                      std::int64_t& worst_bits, unsigned& all_finite) {
  std::int64_t worst = worst_bits;
  unsigned finite = all_finite;
  for (std::size_t i = begin; i < end; ++i) {
    const bool fixed = inv_m[i] == 0.0;
    const double kick_v = half_dt * inv_m[i], kick_w = half_dt * inv_i[i];
    Vec2 vi = v[i];
    const double w_before = w[i];
    double wi = w_before, ti = torque[i];
    const Vec2 fi = f[i];
    if constexpr (Closing) close_step(vi, wi, fi, ti, diameter[i], true, kick_v, kick_w);
    half_kick(vi, wi, fi, ti, kick_v, kick_w);
    const Vec2 xi = x[i];
    const Vec2 moved_to{xi.x + dt * vi.x, xi.z + dt * vi.z};
    const Vec2 shift = moved_to - ref[i];
    const double d2 = dot(shift, shift);
    const double v2 = dot(vi, vi);
    const double floor_z = floor_base_z[i] + z_b;
    const std::int64_t mask = -static_cast<std::int64_t>(fixed);
    x[i] = {pick(mask, xi.x, moved_to.x), pick(mask, floor_z, moved_to.z)};
    v[i] = {pick(mask, 0.0, vi.x), pick(mask, v_b, vi.z)};
    w[i] = pick(mask, w_before, wi);
    f[i] = {0.0, weight[i]};
    torque[i] = 0.0;
    finite &= static_cast<unsigned>(fixed) |
              (static_cast<unsigned>(std::isfinite(d2)) & static_cast<unsigned>(std::isfinite(v2)));
    const std::int64_t bits = ~mask & std::bit_cast<std::int64_t>(d2);
    worst = bits > worst ? bits : worst;
  }
  worst_bits = worst;
  all_finite = finite;
}

}  // namespace

template <int Dimension, bool Closing, bool Post>
void World::kick_drift_grains(std::size_t begin, std::size_t end, double half_dt, double z_b, double v_b,
                              double& max_d2, bool& finite) {
  using S = std::conditional_t<Dimension == 2, Planar, Spatial>;
  using Vector = typename S::Vector;
  using Spin = typename S::Spin;
  Vector* x = hot<Dimension>(plane_.position, grains_.position);
  Vector* v = hot<Dimension>(plane_.velocity, grains_.velocity);
  Spin* w = hot<Dimension>(plane_.spin, grains_.spin);
  Vector* f = hot<Dimension>(plane_.force, grains_.force);
  Spin* torque = hot<Dimension>(plane_.torque, grains_.torque);
  const Vector* ref = hot<Dimension>(plane_.reference, reference_position_);
  const double* inv_m = grains_.inverse_mass.data();
  const double* inv_i = grains_.inverse_inertia.data();
  const double* floor_base_z = grains_.floor_base_z.data();
  const double* diameter = grains_.diameter.data();
  const GrainKind* kind = grains_.kind.data();
  const double dt = config_.dt;
  double worst = max_d2;
  unsigned all_finite = finite ? 1U : 0U;
  if constexpr (Dimension == 2) {
    std::int64_t worst_bits = std::bit_cast<std::int64_t>(worst);
    kick_drift_plane<Closing>(begin, end, half_dt, dt, z_b, v_b, x, v, w, f, torque, ref, plane_.weight.data(), inv_m,
                              inv_i, floor_base_z, diameter, worst_bits, all_finite);
    max_d2 = std::bit_cast<double>(worst_bits);
  } else {
    const bool fetch_ahead = fetch_ahead_of_cache();
    for (std::size_t i = begin; i < end; ++i) {
      // The floor grains' heights are read only here, a few grains apart (the bottom of
      // each column of cells), which the hardware does not fetch ahead of a large pile.
      if (fetch_ahead) __builtin_prefetch(floor_base_z + (i + 64 < end ? i + 64 : i));
      if (inv_m[i] == 0.0) {
        // A floor grain: zero inverse mass and inertia, its motion prescribed (SPEC §5);
        // a free grain's image: placed from its owner after this pass.
        f[i] = {};
        torque[i] = {};
        if (kind[i] == GrainKind::image) continue;
        x[i].z = floor_base_z[i] + z_b;
        v[i] = {0.0, 0.0, v_b};
        continue;
      }
      const double kick_v = half_dt * inv_m[i], kick_w = half_dt * inv_i[i];
      // The grain's state in locals, so that the two kicks are not stored and read back
      // in between (the arrays might alias, as far as the compiler knows).
      Vector vi = v[i];
      Spin wi = w[i], ti = torque[i];
      const Vector fi = f[i];
      if constexpr (Closing) close_step(vi, wi, fi, ti, diameter[i], true, kick_v, kick_w);
      half_kick(vi, wi, fi, ti, kick_v, kick_w);
      v[i] = vi;
      w[i] = wi;
      x[i] += dt * vi;
      const Vector moved = x[i] - ref[i];
      const double d2 = dot(moved, moved);
      const double v2 = dot(vi, vi);
      // The forces of the new positions start from the weight; the contacts add to it.
      f[i] = weight(inv_m[i]);
      torque[i] = {};
      if constexpr (Post) {
        if (near_post(i)) f[i] += post_force(i);
      }
      // Without a branch per grain: a blow-up is rare, and check_finite names the grain.
      all_finite &= static_cast<unsigned>(std::isfinite(d2)) & static_cast<unsigned>(std::isfinite(v2));
      worst = std::max(worst, d2);
    }
    max_d2 = worst;
  }
  finite = all_finite != 0U;
}

void World::enter_plane() {
  if (plane_current_ || config_.dimension != 2) return;
  const std::size_t n = grains_.size();
  plane_.position.resize(n);
  plane_.velocity.resize(n);
  plane_.force.resize(n);
  plane_.reference.resize(n);
  plane_.spin.resize(n);
  plane_.torque.resize(n);
  plane_.weight.resize(n);
  const bool have_reference = reference_position_.size() == n;
  const Vec3* ref = have_reference ? reference_position_.data() : grains_.position.data();
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(n))
  for (std::size_t i = 0; i < n; ++i) {
    plane_.position[i] = {grains_.position[i].x, grains_.position[i].z};
    plane_.velocity[i] = {grains_.velocity[i].x, grains_.velocity[i].z};
    plane_.force[i] = {grains_.force[i].x, grains_.force[i].z};
    plane_.reference[i] = {ref[i].x, ref[i].z};
    plane_.spin[i] = grains_.spin[i].y;
    plane_.torque[i] = grains_.torque[i].y;
    plane_.weight[i] = weight(grains_.inverse_mass[i]).z;
  }
  plane_current_ = true;
}

void World::leave_plane() {
  if (!plane_current_) return;
  const std::size_t n = grains_.size();
  reference_position_.resize(n);
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(n))
  for (std::size_t i = 0; i < n; ++i) {
    grains_.position[i] = {plane_.position[i].x, 0.0, plane_.position[i].z};
    grains_.velocity[i] = {plane_.velocity[i].x, 0.0, plane_.velocity[i].z};
    grains_.force[i] = {plane_.force[i].x, 0.0, plane_.force[i].z};
    grains_.spin[i] = {0.0, plane_.spin[i], 0.0};
    grains_.torque[i] = {0.0, plane_.torque[i], 0.0};
    reference_position_[i] = {plane_.reference[i].x, 0.0, plane_.reference[i].z};
  }
  plane_current_ = false;
}

void World::kick_drift_and_measure(double half_dt, double t) {
  // The previous step's closing half kick, by the same half step, in this pass.
  const bool closing = closing_pending_;
  closing_pending_ = false;
  const bool post = config_.post_radius > 0.0;
  const bool planar = config_.dimension == 2;
  enter_plane();
  const double z_b = config_.floor.height(t);
  const double v_b = config_.floor.velocity(t);
  double max_d2 = 0.0;
  bool finite = true;
  // Threaded like the force stage (by its pair count), so that both use one team.
#pragma omp parallel num_threads(threads_) if (parallel(contacts_.size())) reduction(max : max_d2) reduction(&& : finite)
  {
    // The grains of this thread's blocks (as in the force stage, so each stays in its cache).
    const auto range = thread_grains(omp_get_thread_num(), omp_get_num_threads());
    // One loop for each case, compiled without the tests that do not vary from grain to grain.
    const auto pass = [&]<bool Closing>() {
      if (planar) {
        kick_drift_grains<2, Closing, false>(range.first, range.second, half_dt, z_b, v_b, max_d2, finite);
      } else if (post) {
        kick_drift_grains<3, Closing, true>(range.first, range.second, half_dt, z_b, v_b, max_d2, finite);
      } else {
        kick_drift_grains<3, Closing, false>(range.first, range.second, half_dt, z_b, v_b, max_d2, finite);
      }
    };
    if (closing) pass.template operator()<true>();
    else pass.template operator()<false>();
  }
  if (!finite) check_finite();
  max_free_displacement_ = std::sqrt(max_d2);
  place_images();
}

void World::place_images() {
  if (images_.empty()) return;
  Vec3* x = grains_.position.data();
  Vec3* v = grains_.velocity.data();
  Vec3* w = grains_.spin.data();
  const std::uint32_t* owner = grains_.owner.data();
  const SectorRotation turn = rotation();
  for (const std::uint32_t g : images_) {
    const std::uint32_t o = owner[g];
    x[g] = turn(x[o]);
    v[g] = turn(v[o]);
    w[g] = turn(w[o]);
  }
}

void World::fold_images(bool then_kick) {
  Vec3* f = grains_.force.data();
  Vec3* t = grains_.torque.data();
  const std::uint32_t* owner = grains_.owner.data();
  const SectorRotation back = rotation().inverse();
  // One image per owner: each owner gets one addition, in a fixed order.
  for (const std::uint32_t g : images_) {
    f[owner[g]] += back(f[g]);
    t[owner[g]] += back(t[g]);
  }
  if (!then_kick) return;
  const double half_dt = 0.5 * config_.dt;
  Vec3* v = grains_.velocity.data();
  Vec3* w = grains_.spin.data();
  const double* inv_m = grains_.inverse_mass.data();
  const double* inv_i = grains_.inverse_inertia.data();
  const std::size_t n = grains_.size();
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(n))
  for (std::size_t i = 0; i < n; ++i) {
    if (inv_m[i] == 0.0) continue;
    half_kick(v[i], w[i], f[i], t[i], half_dt * inv_m[i], half_dt * inv_i[i]);  // sectors are 3D
  }
}

Vec3 World::post_force(std::size_t i) const {
  const Vec3& x = grains_.position[i];
  const double reach = config_.post_radius + 0.5 * grains_.diameter[i];
  if (!near_post(i)) return {};
  const double rho = std::hypot(x.x, x.y);
  const double overlap = reach - rho;
  if (!(overlap > 0.0)) return {};
  // Outward along the radius; on the axis itself, along +x.
  const Vec3 n = rho > 0.0 ? Vec3{x.x / rho, x.y / rho, 0.0} : Vec3{1.0, 0.0, 0.0};
  const double normal_speed = dot(grains_.velocity[i], n);
  const double d = grains_.diameter[i];
  const double inv_m = grains_.inverse_mass[i];
  const double push = std::visit(
      [&](const auto& law) {
        using Law = std::decay_t<decltype(law)>;
        std::array<double, Law::kPairConstants> constants{};
        if constexpr (Law::kPairConstants > 0) law.pair_constants(d, d, inv_m, 0.0, constants.data());
        return law.respond(overlap, normal_speed, constants).normal_force;
      },
      config_.law);
  return push * n;
}

void World::list_images() {
  images_.clear();
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    if (grains_.kind[i] == GrainKind::image) images_.push_back(static_cast<std::uint32_t>(i));
  }
}

std::uint64_t World::step_leaving_closing_kick(bool another_follows, std::uint64_t max_steps) {
  if (!prepared_) prepare();
  const double dt = config_.dt;
  // Velocity Verlet (SPEC §4): half kick, drift (the floor moved to the new time), forces
  // at the new positions, half kick. The last half kick is left to the next step's first
  // pass (or finish_step), which gives it before its own: the same operations on each
  // grain in the same order, in one pass over the grains instead of two. When another
  // step follows at once, the force stage itself runs that pass, a block at a time.
  if (drifted_ahead_) {
    drifted_ahead_ = false;
  } else {
    kick_drift_and_measure(0.5 * dt, time_origin_ + static_cast<double>(steps_ + 1) * dt);
  }
  ++steps_;
  if (rebuild_requested_ || needs_rebuild(max_free_displacement_)) rebuild_neighbours();
  if (images_.empty()) {
    // The blocks hold every grain after a rebuild, which adding a grain requests.
    const bool ahead = another_follows && contacts_.blocks() > 0 && contacts_.block_begin.back() == grains_.size();
    const std::uint64_t taken = ahead ? compute_forces(dt, Closing::drift_ahead, std::max<std::uint64_t>(max_steps, 1))
                                      : compute_forces(dt, Closing::pending);
    closing_pending_ = !ahead;
    drifted_ahead_ = ahead;
    return taken;
  }
  // A sector's images fold their torques onto their owners first (fold_images).
  compute_forces(dt, Closing::torques_and_kick);
  return 1;
}

void World::finish_step() {
  if (!closing_pending_) return;
  closing_pending_ = false;
  const double* d = grains_.diameter.data();
  const double* inv_m = grains_.inverse_mass.data();
  const double* inv_i = grains_.inverse_inertia.data();
  const double half_dt = 0.5 * config_.dt;
  const std::size_t n = grains_.size();
  const auto close_all = [&](auto* v, auto* w, const auto* f, auto* t) {
#pragma omp parallel for schedule(static) num_threads(threads_) if (parallel(n))
    for (std::size_t i = 0; i < n; ++i) {
      close_step(v[i], w[i], f[i], t[i], d[i], inv_m[i] != 0.0, half_dt * inv_m[i], half_dt * inv_i[i]);
    }
  };
  if (config_.dimension == 2) {
    enter_plane();
    close_all(plane_.velocity.data(), plane_.spin.data(), plane_.force.data(), plane_.torque.data());
  } else {
    close_all(grains_.velocity.data(), grains_.spin.data(), grains_.force.data(), grains_.torque.data());
  }
}

void World::step() {
  step_leaving_closing_kick(false);
  finish_step();
}

void World::advance_to(double t_end) {
  // Whether the loop goes on after the step from step count s: time() then, by the same
  // expression.
  const auto another_after = [&](std::uint64_t s) {
    return time_origin_ + static_cast<double>(s + 1) * config_.dt < t_end;
  };
  while (time() < t_end) {
    // The steps from here that another follows (taken in runs where they can), then the last.
    std::uint64_t following = 0;
    while (another_after(steps_ + following)) ++following;
    while (following > 0) following -= step_leaving_closing_kick(true, following);
    if (time() < t_end) step_leaving_closing_kick(false);
  }
  finish_step();
}

void World::advance_steps(std::uint64_t n) {
  for (std::uint64_t s = 0; s < n;) s += step_leaving_closing_kick(s + 1 < n, n - 1 - s);
  finish_step();
}

void World::BlockFlag::wait_for(std::uint64_t n) const {
  // The block waited for is among the first its thread does, so this rarely spins; should
  // the threads outnumber the cores, it lets the neighbour run.
  for (unsigned spins = 0; evaluation.load(std::memory_order_acquire) != n; ++spins) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
    if (spins >= 1024) std::this_thread::yield();
  }
}

std::pair<std::size_t, std::size_t> World::thread_blocks(int thread, int team) const {
  const auto& block_begin = contacts_.block_begin;
  const std::size_t blocks = contacts_.blocks();
  const auto start = [&](int k) -> std::size_t {
    if (k <= 0) return 0;
    if (k >= team) return blocks;
    // The first block whose first pair is at or past k/team of the pairs.
    const std::uint64_t target = static_cast<std::uint64_t>(contacts_.size()) * static_cast<std::uint64_t>(k) /
                                 static_cast<std::uint64_t>(team);
    std::size_t lo = 0, hi = blocks;
    while (lo < hi) {
      const std::size_t mid = (lo + hi) / 2;
      if (contacts_.pair_begin[block_begin[mid]] < target) lo = mid + 1;
      else hi = mid;
    }
    return lo;
  };
  return {start(thread), start(thread + 1)};
}

std::pair<std::size_t, std::size_t> World::thread_grains(int thread, int team) const {
  const std::size_t n = grains_.size();
  const auto& block_begin = contacts_.block_begin;
  if (block_begin.empty() || block_begin.back() != n) return even_share(n, thread, team);
  const auto blocks = thread_blocks(thread, team);
  return {block_begin[blocks.first], block_begin[blocks.second]};
}

std::uint64_t World::compute_forces(double history_dt, Closing closing, std::uint64_t max_steps) {
  enter_plane();  // in 2D
  // One force loop per space and law, each compiled with the law's arithmetic inline.
  const auto force_loop = [&](Closing then, std::uint64_t evaluations) {
    return std::visit(
        [&](const auto& law) {
          if (config_.dimension == 2) return compute_forces_in<Planar>(law, history_dt, then, evaluations);
          return compute_forces_in<Spatial>(law, history_dt, then, evaluations);
        },
        config_.law);
  };
  if (images_.empty()) return force_loop(closing, max_steps);
  // In a sector the images' torques reach their owners before the kick.
  force_loop(Closing::torques, 1);
  fold_images(closing == Closing::torques_and_kick);
  return 1;
}

template <class S, class Law>
std::uint64_t World::compute_forces_in(const Law& law, double history_dt, Closing closing, std::uint64_t max_steps) {
  const std::size_t pairs = contacts_.size();
  // The plane's copy of the state in 2D (plane_), the grains' own arrays in 3D.
  using Vector = typename S::Vector;
  using Spin = typename S::Spin;
  const Vector* x = hot<S::dimension>(plane_.position, grains_.position);
  Vector* v = hot<S::dimension>(plane_.velocity, grains_.velocity);
  Vector* f = hot<S::dimension>(plane_.force, grains_.force);
  Spin* w = hot<S::dimension>(plane_.spin, grains_.spin);
  Spin* t = hot<S::dimension>(plane_.torque, grains_.torque);  // sums n x F_t over the contacts until the last stage
  const double* d = grains_.diameter.data();
  const double* inv_m = grains_.inverse_mass.data();
  const std::uint32_t* first = contacts_.first.data();
  const std::uint32_t* second = contacts_.second.data();
  const std::uint32_t* pair_begin = contacts_.pair_begin.data();
  const std::uint32_t* block_begin = contacts_.block_begin.data();
  Vec3* spring = contacts_.spring.data();
  std::uint8_t* in_contact = contacts_.touching.data();
  const double dt = history_dt;
  const bool kick = closing == Closing::torques_and_kick;
  const double half_dt = 0.5 * config_.dt;
  const double* inv_i = grains_.inverse_inertia.data();
  const double limit = config_.max_overlap_fraction;
  const bool fetch_ahead = fetch_ahead_of_cache();
  // With drift_ahead: the next step's first half (kick_drift_and_measure's pass), given to
  // each block's grains once both blocks whose pairs reach them are done; the floor at
  // the next step's time, and the largest displacement and finiteness over all grains.
  const bool ahead = closing == Closing::drift_ahead;
  const bool post = config_.post_radius > 0.0;
  // A run of steps (drift_ahead only): each evaluation after the first is that of a step of
  // its own, taken by the same team of threads without leaving it (a team's start and end
  // cost more than the barrier between two steps). The run ends early where a step needs a
  // rebuild (left to the caller) or a value is past its limit (reported below).
  const std::uint64_t first_step = steps_;
  const std::uint64_t first_evaluation = force_evaluations_;
  std::uint64_t evaluations = 0;
  Partial total;

  // The hand-off between neighbouring threads (see the stage below): block b's flag holds
  // the number of the evaluation whose pairs are done there.
  const std::size_t blocks = contacts_.blocks();
  if (block_done_.size() < blocks + 1) block_done_ = std::vector<BlockFlag>(blocks + 1);
  BlockFlag* done = block_done_.data();
  if (sweep_orders_.size() < static_cast<std::size_t>(threads_)) sweep_orders_.resize(static_cast<std::size_t>(threads_));
  // Each thread's share of the values gathered over the grains and pairs, in two sets
  // used by turns (a thread may write the next evaluation's while another still reads
  // this one's), read by every thread at the end of an evaluation (below). Kept from one
  // call to the next: a share's flag holds an evaluation's number, which never repeats.
  if (shares_.size() < 2 * static_cast<std::size_t>(threads_)) {
    shares_ = std::vector<SharedPartial>(2 * static_cast<std::size_t>(threads_));
  }

#pragma omp parallel num_threads(threads_) if (parallel(pairs))
  {
    // Stage: contacts. A pair adds its force to both of its grains (i in block b, j in b or
    // b + 1), so a grain of block b gets the contributions of blocks b - 1 and b; it takes
    // those of the even one of the two first, each block's in list order, so every grain
    // sums its contributions in the same order at any thread count.
    // Each thread sweeps a contiguous run of blocks (about equal pair counts), so its
    // grains stay in its cache from step to step, in block_sweep's order: an odd block
    // after both its even neighbours. Where that neighbour is another thread's (at the
    // ends of the run), it waits for that block's flag, which the other thread sets first
    // thing; no barrier.
    const int me = omp_get_thread_num();
    const int team = omp_get_num_threads();
    const auto my_blocks = thread_blocks(me, team);
    std::vector<BlockVisit>& order = sweep_orders_[static_cast<std::size_t>(me)];
    block_sweep(my_blocks.first, my_blocks.second, blocks, order);
    Partial seen;  // this thread's copy of the last evaluation's values
    for (std::uint64_t e = 0; e < max_steps; ++e) {
      if (e > 0) {
        // The step this evaluation belongs to: as step_leaving_closing_kick, the largest free
        // displacement first, then the step counted unless it needs a rebuild. Every thread
        // decides alike, from the same values.
        const double displacement = std::sqrt(seen.max_d2);
        const bool rebuild = needs_rebuild(displacement);
        if (me == 0) {
          max_free_displacement_ = displacement;
          if (!rebuild) ++steps_;
        }
        if (rebuild) break;
      }
      const std::uint64_t evaluation = first_evaluation + e + 1;
      const double next_time = time_origin_ + static_cast<double>(first_step + e + 1) * config_.dt;
      const double z_b = ahead ? config_.floor.height(next_time) : 0.0;
      const double v_b = ahead ? config_.floor.velocity(next_time) : 0.0;
      double my_worst_overlap = 0.0;
      OverlapExcess my_excess;
      double my_max_d2 = 0.0;
      bool my_finite = true;
      const auto drift_block = [&](std::size_t c) {
        const std::size_t begin = block_begin[c], end = block_begin[c + 1];
        if constexpr (S::dimension == 2) {
          kick_drift_grains<2, true, false>(begin, end, half_dt, z_b, v_b, my_max_d2, my_finite);
        } else if (post) {
          kick_drift_grains<3, true, true>(begin, end, half_dt, z_b, v_b, my_max_d2, my_finite);
        } else {
          kick_drift_grains<3, true, false>(begin, end, half_dt, z_b, v_b, my_max_d2, my_finite);
        }
      };
      for (const BlockVisit& visit : order) {
        const std::size_t b = visit.block;
        if (!visit.pairs) {
          // The drift entry: this run's first block, once the previous thread's last is done.
          if (ahead) {
            done[b - 1].wait_for(evaluation);
            drift_block(b);
          }
          continue;
        }
        if (visit.wait_before) done[b - 1].wait_for(evaluation);
        if (visit.wait_after) done[b + 1].wait_for(evaluation);
        // The block's pairs a batch of candidates at a time, in list order: first which
        // of them touch (no branch per pair: each is written to the batch and only the
        // touching ones advance it), then the contact law on the touching ones,
        // a SIMD vector at a time, then each pair's force added to its two grains in list
        // order, so every grain sums its contributions in the same order at any thread
        // count.
        // A touching pair's index, with kTouchedBefore set if it touched at the last evaluation.
        std::uint32_t touching_pair[kContactBatch];
        ContactBatchOf<S, Law> batch;
        double block_worst_overlap = 0.0;
        const std::uint32_t block_first = pair_begin[block_begin[b]], block_end = pair_begin[block_begin[b + 1]];
        for (std::uint32_t chunk = block_first; chunk < block_end; chunk += kContactBatch) {
          const std::uint32_t end = std::min(block_end, chunk + kContactBatch);
          std::uint32_t touching = 0;
          for (std::uint32_t p = chunk; p < end; ++p) {
            const std::uint32_t i = first[p], j = second[p];
            const Vector r_ij = x[i] - x[j];
            const double contact_distance = 0.5 * (d[i] + d[j]);
            const double dist2 = dot(r_ij, r_ij);
            const std::uint8_t now = dist2 <= contact_distance * contact_distance ? 1U : 0U;
            if constexpr (S::dimension == 3) {
              // The partner's velocity and spin, read below if the pair touches: the
              // partner is often in the next slab of cells, whose grains are not in cache.
              __builtin_prefetch(&v[j]);
              __builtin_prefetch(&w[j]);
              // The spring of the pair a chunk ahead: at a large pile's size the springs
              // come from main memory, sparsely (only the touching pairs' are read), and
              // the hardware prefetch lags. One per pair spreads the misses over the chunk
              // (a burst of the next chunk's lines at once filled the miss queue).
              __builtin_prefetch(&spring[p + kContactBatch < block_end ? p + kContactBatch : p]);
            }
            touching_pair[touching] = p | (in_contact[p] ? ContactList::kTouchedBefore : 0U);
            in_contact[p] = now;
            touching += now;
          }
          for (std::uint32_t k = 0; k < touching; ++k) {
            const std::uint32_t p = touching_pair[k] & ~ContactList::kTouchedBefore;
            const std::uint32_t i = first[p], j = second[p];
            if constexpr (S::dimension == 3) {
              // The partner's force and torque, added to once the batch is evaluated.
              if (fetch_ahead) {
                __builtin_prefetch(&f[j], 1);
                __builtin_prefetch(&t[j], 1);
              }
            }
            // The same operations as the candidate loop's, so the same bits, for the few
            // candidates that touch.
            const Vector r_ij = x[i] - x[j];
            batch.rx[k] = r_ij.x;
            batch.rz[k] = r_ij.z;
            if constexpr (S::dimension == 3) batch.ry[k] = r_ij.y;
            batch.dist2[k] = dot(r_ij, r_ij);
            batch.reach[k] = 0.5 * (d[i] + d[j]);
            // A contact that has just formed starts from no history (SPEC §3).
            const Vec3 u = (touching_pair[k] & ContactList::kTouchedBefore) != 0U ? spring[p] : Vec3{};
            batch.ux[k] = u.x;
            batch.uz[k] = u.z;
            const Vector relative_velocity = v[i] - v[j];
            batch.vx[k] = relative_velocity.x;
            batch.vz[k] = relative_velocity.z;
            if constexpr (Law::kPairConstants > 0) {
              double constants[Law::kPairConstants];
              law.pair_constants(d[i], d[j], inv_m[i], inv_m[j], constants);
              for (std::size_t c = 0; c < Law::kPairConstants; ++c) batch.pair[c][k] = constants[c];
            }
            if constexpr (S::dimension == 3) {
              batch.uy[k] = u.y;
              batch.vy[k] = relative_velocity.y;
              const Vec3 lever = (0.5 * d[i]) * w[i] + (0.5 * d[j]) * w[j];
              batch.lx[k] = lever.x;
              batch.ly[k] = lever.y;
              batch.lz[k] = lever.z;
            } else {
              batch.lever[k] = (0.5 * d[i]) * w[i] + (0.5 * d[j]) * w[j];
            }
          }
          batch.evaluate(touching, law, dt);
          for (std::uint32_t k = 0; k < touching; ++k) {
            const std::uint32_t p = touching_pair[k] & ~ContactList::kTouchedBefore;
            const std::uint32_t i = first[p], j = second[p];
            if constexpr (S::dimension == 3) {
              spring[p] = {batch.ux[k], batch.uy[k], batch.uz[k]};
              const Vec3 force{batch.fx[k], batch.fy[k], batch.fz[k]};
              const Vec3 nxf{batch.tx[k], batch.ty[k], batch.tz[k]};
              f[i] += force;
              t[i] += nxf;
              f[j] -= force;
              t[j] += nxf;
            } else {
              spring[p] = {batch.ux[k], 0.0, batch.uz[k]};
              f[i].x += batch.fx[k];
              f[i].z += batch.fz[k];
              t[i] += batch.nxf[k];
              f[j].x -= batch.fx[k];
              f[j].z -= batch.fz[k];
              t[j] += batch.nxf[k];
            }
            block_worst_overlap = std::max(block_worst_overlap, batch.overlap[k] / std::min(d[i], d[j]));
          }
        }
        if (!(block_worst_overlap <= limit)) {
          // Rare: the block's first pair past the limit, from the positions (not moved yet).
          for (std::uint32_t p = block_first; p < block_end && p < my_excess.pair; ++p) {
            const std::uint32_t i = first[p], j = second[p];
            const Vector r_ij = x[i] - x[j];
            const double fraction = (0.5 * (d[i] + d[j]) - std::sqrt(dot(r_ij, r_ij))) / std::min(d[i], d[j]);
            if (!(fraction <= limit)) {
              my_excess = {p, fraction};
              break;
            }
          }
        }
        my_worst_overlap = std::max(my_worst_overlap, block_worst_overlap);
        if (visit.signal) done[b].set(evaluation);
        if (ahead) {
          // An odd block comes after both its even neighbours: its own grains and the next
          // block's have all their contributions now (those of blocks b - 1, b and b, b + 1),
          // and no pair left in this stage reads them. Block 0 has only its own.
          if (visit.drift) drift_block(b);
          if (visit.drift_next) drift_block(b + 1);
        }
      }
      // The evaluation ends as at a barrier: the next step's decision (whether it needs a
      // rebuild) takes every thread's share, and its pairs read grains that the
      // neighbouring thread moved. Each thread leaves its share and flags it; each waits
      // for every flag (what is written before a flag is set is seen after it is seen).
      // That is two cache lines from each thread to each other, where a barrier of the
      // runtime took about three times as long here (bench/RESULTS.md).
      SharedPartial* const set = shares_.data() + (e & 1U) * static_cast<std::size_t>(threads_);
      set[me].partial = {my_worst_overlap, my_excess, my_max_d2, my_finite};
      set[me].ready.set(evaluation);
      seen = Partial{};
      for (int other = 0; other < team; ++other) {
        set[other].ready.wait_for(evaluation);
        seen.add(set[other].partial);
      }
      if (me == 0) {
        total = seen;
        evaluations = e + 1;
      }
      if (closing == Closing::torques || closing == Closing::torques_and_kick) {
        // Stage: torques, T_k = -(d_k/2) n x F_t for both grains of a pair (SPEC §3), and
        // the closing half kick of the step, over this thread's grains.
        const auto my_grains = thread_grains(me, team);
        for (std::size_t i = my_grains.first; i < my_grains.second; ++i) {
          close_step(v[i], w[i], f[i], t[i], d[i], kick && inv_m[i] != 0.0, half_dt * inv_m[i], half_dt * inv_i[i]);
        }
      }
      if (!(seen.worst_overlap <= limit) || (ahead && !seen.finite)) break;
    }
  }
  force_evaluations_ = first_evaluation + evaluations;
  if (!(total.worst_overlap <= limit)) report_overlap(total.excess);
  if (ahead) {
    if (!total.finite) check_finite();
    max_free_displacement_ = std::sqrt(total.max_d2);
  }
  return evaluations;
}

void World::check_finite() const {
  sync_grains();
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    const Vec3& x = grains_.position[i];
    const Vec3& v = grains_.velocity[i];
    if (!std::isfinite(dot(x, x))) throw BlowUp(steps_, time(), grains_.id[i], "position is not finite");
    if (!std::isfinite(dot(v, v))) throw BlowUp(steps_, time(), grains_.id[i], "velocity is not finite");
  }
  throw BlowUp(steps_, time(), 0, "non-finite value");
}

void World::report_overlap(const OverlapExcess& excess) const {
  if (excess.pair < contacts_.size()) {
    const auto i = contacts_.first[excess.pair], j = contacts_.second[excess.pair];
    throw BlowUp(steps_, time(), grains_.id[i],
                 "overlap " + std::to_string(excess.fraction) + " of the smaller diameter with grain " +
                     std::to_string(grains_.id[j]) + " exceeds the limit " +
                     std::to_string(config_.max_overlap_fraction));
  }
  throw BlowUp(steps_, time(), 0, "overlap is not finite");
}

Energies World::energies() const {
  sync_grains();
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
    e.elastic += std::visit(
        [&](const auto& law) {
          return law.elastic_energy(overlap, contacts_.history(p), grains_.diameter[i], grains_.diameter[j]);
        },
        config_.law);
  }
  return e;
}

double World::kinetic_energy_per_free_grain() const {
  sync_grains();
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
  sync_grains();
  std::uint64_t h = util::fnv1a64(&steps_, sizeof steps_);
  const double t = time();
  h = util::fnv1a64(&t, sizeof t, h);
  for (std::size_t i = 0; i < grains_.size(); ++i) {
    h = util::fnv1a64(&grains_.id[i], sizeof(std::uint64_t), h);
    h = util::fnv1a64(&grains_.position[i], sizeof(Vec3), h);
    h = util::fnv1a64(&grains_.velocity[i], sizeof(Vec3), h);
    h = util::fnv1a64(&grains_.spin[i], sizeof(Vec3), h);
  }
  for (std::size_t p = 0; p < contacts_.size(); ++p) {
    const Vec3 u = contacts_.history(p);
    h = util::fnv1a64(&u, sizeof(Vec3), h);
  }
  return util::hex64(h);
}

}  // namespace pileflow::dem
