#pragma once
// The DEM world: grains, contacts with history, the vibrating floor, and the step.
// A step reads as stages: kick-drift -> floor -> neighbours (when needed) -> contacts and
// forces -> kick. Deterministic for any thread count: grains are sorted into slabs of
// cells (see ContactList::block_begin); a pair only joins grains of one slab or of two
// neighbouring ones, so threads can sweep runs of slabs in parallel, every pair adding its
// force to both grains at once, and every grain receives its contributions in the same
// order whatever the number of threads (each odd slab after its even neighbours,
// block_sweep.h).
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <limits>
#include <utility>
#include <string>
#include <vector>

#include "core/dem/block_sweep.h"
#include "core/dem/contact_law.h"
#include "core/dem/floor.h"
#include "core/dem/grains.h"
#include "core/dem/sector.h"
#include "core/dem/space.h"

namespace pileflow::dem {

struct WorldConfig {
  int dimension = 3;  // 2: disks in the x-z plane spinning about y; 3: spheres
  ContactLaw law = LinearLaw{};  // with its derived constants (derive_contact_law)
  double dt = 1e-3;
  double gravity = 1.0;  // along -z
  // Verlet skin beyond contact distance between two free grains, core units (d). Pairs
  // with a floor grain get the floor's excursion (2A) on top, since the floor moves by up
  // to that much between rebuilds without ever triggering one.
  double skin = default_skin(3);
  // The fastest skin measured for each dimension (bench/RESULTS.md): a thicker one means
  // fewer rebuilds but more candidate pairs looked at every step, and a 2D pile's rebuild
  // costs more steps' worth than a 3D one's. Jobs and scenes take it for their dimension.
  static constexpr double default_skin(int dimension) { return dimension == 2 ? 0.45 : 0.3; }
  // Free grains whose centre is below z = 0 and farther than this from the z axis leave
  // the disk (SPEC §6) and are removed at the next neighbour rebuild.
  double removal_radius = std::numeric_limits<double>::infinity();
  // Free grains whose centre is below z = -removal_depth are removed at the next rebuild
  // wherever they are: only a grain that went round the disk edge gets under the floor,
  // and there it falls for ever (and one such runaway grain, rebuilding the neighbour
  // lists every step over a grid stretched to its depth, slowed a whole job several times).
  double removal_depth = std::numeric_limits<double>::infinity();
  // Blow-up: an overlap above this fraction of the smaller diameter stops the run.
  double max_overlap_fraction = 0.25;
  FloorMotion floor;
  // A periodic sector (core/dem/sector.h), 3D only: the wedge 0 <= phi < sector_angle
  // (radians, at most pi; 0: no sector, the whole space) and the radius of the
  // frictionless post on the z axis (0: none), which pushes a grain off as a fixed grain of
  // its own size would, along the radius.
  double sector_angle = 0.0;
  double post_radius = 0.0;
};

struct Energies {
  double kinetic = 0.0, rotational = 0.0, potential = 0.0, elastic = 0.0;
  std::size_t contacts = 0;
  double total() const { return kinetic + rotational + potential + elastic; }
};

// Thread t's share [begin, end) of n items split evenly over a team.
inline std::pair<std::size_t, std::size_t> even_share(std::size_t n, int t, int team) {
  const auto parts = static_cast<std::size_t>(team);
  return {n * static_cast<std::size_t>(t) / parts, n * static_cast<std::size_t>(t + 1) / parts};
}

struct RemovalTally {
  std::uint64_t count = 0;
  double volume = 0.0;  // sum of grain volumes (3D) or areas (2D), core units
};

// Candidate pairs (within contact distance plus skin) as structure of arrays, grouped by
// their first grain: pair p joins grains first[p] < second[p] (indices into the current
// grain order), and grain i's pairs are [pair_begin[i], pair_begin[i + 1]) in increasing
// second[p]. touching[p] says whether the pair touched at the last force evaluation;
// only then is spring[p] its tangential history (a separated pair has none, SPEC §3, and
// its stale spring is never read: history() gives zero).
struct ContactList {
  // Unfilled: the rebuild writes every element, on the thread that lists the pair.
  UnfilledArray<std::uint32_t> first, second;
  UnfilledArray<Vec3> spring;
  UnfilledArray<std::uint8_t> touching;
  Vec3 history(std::size_t p) const { return touching[p] ? spring[p] : Vec3{}; }
  UnfilledArray<std::uint32_t> pair_begin;  // size grains + 1
  // The force loop marks a pair's index with this bit while it batches the touching pairs
  // (set: the pair touched at the last evaluation), so a list holds fewer pairs than it.
  static constexpr std::uint32_t kTouchedBefore = std::uint32_t{1} << 31;
  // Grains [block_begin[b], block_begin[b + 1]) form block b: one slab of cells along x.
  // A pair's second grain lies in its first grain's block or in the next one.
  std::vector<std::uint32_t> block_begin;
  std::size_t blocks() const { return block_begin.empty() ? 0 : block_begin.size() - 1; }
  std::size_t size() const { return first.size(); }
};

class World {
 public:
  explicit World(const WorldConfig& config, int threads = 1);

  // Adds a grain of diameter d with mass m (d)^2 (2D) or m (d)^3 (3D), m = 1 for d = 1
  // (SPEC §2). Floor grains follow the floor motion from their current height.
  std::uint64_t add_grain(const Vec3& position, const Vec3& velocity, const Vec3& spin,
                          double diameter, GrainKind kind);

  // One whole step (SPEC §4).
  void step();
  // Steps until time() >= t_end (whole steps).
  void advance_to(double t_end);
  // n whole steps. advance_to and advance_steps leave the state where as many step() calls
  // would, bit for bit. Between their steps, the closing half kick of one step and the
  // next step's opening half kick and drift run on each block of grains as soon as the
  // force stage is done with it, while its grains are still in cache (no pass of their own).
  void advance_steps(std::uint64_t n);

  double time() const { return time_origin_ + static_cast<double>(steps_) * config_.dt; }
  std::uint64_t steps() const { return steps_; }
  const WorldConfig& config() const { return config_; }
  WorldConfig& mutable_config() { return config_; }
  // Every grain in the arrays, images of a sector included (is_image(kind)); the real ones
  // are those with !is_image(kind). (A 2D world steps on a copy of its state in the
  // plane's components, PlanarGrains below; this brings the arrays up to date first.)
  const Grains& grains() const {
    sync_grains();
    return grains_;
  }
  const ContactList& contacts() const { return contacts_; }
  const RemovalTally& removed() const { return removed_; }
  std::size_t free_grain_count() const;
  std::uint64_t neighbour_rebuilds() const { return rebuilds_; }
  int threads() const { return threads_; }
  void set_threads(int threads) { threads_ = threads < 1 ? 1 : threads; }
  // Loops over fewer items than this run on one thread: thread start-up and barriers cost
  // more than they save on small scenes. The result is the same either way.
  void set_parallel_minimum(std::size_t items) { parallel_minimum_ = items; }
  static constexpr std::size_t kDefaultParallelMinimum = 1024;
  bool parallel(std::size_t items) const { return threads_ > 1 && items >= parallel_minimum_; }
  // A 3D world of at least this many grains fetches ahead of the cache what the hardware
  // does not (fetch_ahead_of_cache below); it changes no value. Set lower for tests.
  void set_fetch_ahead_minimum(std::size_t grains) { fetch_ahead_minimum_ = grains; }
  static constexpr std::size_t kFetchAheadGrains = 100000;

  Energies energies() const;
  double kinetic_energy_per_free_grain() const;
  // Hash of the whole dynamic state (ids, positions, velocities, spins, springs, time).
  std::string state_hash() const;

  // Forces a neighbour rebuild (with re-sorting and history transfer) before the next
  // force evaluation; the physics must not notice.
  void request_rebuild() { rebuild_requested_ = true; }
  // Removes the free grain with this id at the next rebuild (for tests and scenes).
  void remove_grain(std::uint64_t grain_id);
  // Resets the time origin: time() becomes t without stepping (used once, before running).
  void set_time(double t);
  // Evaluates forces for the current state (done automatically before the first step).
  void prepare();

  // Mass and moment of inertia of a grain of diameter d in this world (SPEC §2).
  double grain_mass(double diameter) const;
  double grain_inertia(double diameter) const;
  double grain_volume(double diameter) const;

 private:
  friend struct WorldCodec;

  // A step whose closing half kick (and the torques from the summed n x F_t before it) is
  // left to the next step's first pass or to finish_step(): closing_pending_ says so. With
  // another_follows (the caller takes another step at once, and no sector), the force
  // stage gives it and the next step's first half itself: drifted_ahead_ says so.
  // Where the force stage drifts ahead, up to max_steps such steps, each with another
  // following, in one run (compute_forces). The number of steps taken: at least one.
  std::uint64_t step_leaving_closing_kick(bool another_follows, std::uint64_t max_steps = 1);
  // The closing half kick left pending, if any: the state of a completed step.
  void finish_step();
  // The first half of a step: the previous step's pending closing kick (torques, half
  // kick), then the half kick, drift, the floor placed at time t, the forces reset to the
  // weights, and the largest free displacement since the last rebuild.
  void kick_drift_and_measure(double half_dt, double t);
  // Its pass over grains [begin, end), compiled for each space (the plane's copy of the
  // state in 2D), with or without the pending closing kick and the post; max_d2 and
  // finite are this thread's running values.
  template <int Dimension, bool Closing, bool Post>
  void kick_drift_grains(std::size_t begin, std::size_t end, double half_dt, double z_b, double v_b, double& max_d2,
                         bool& finite);
  void place_floor(double t);
  // A 2D world in the midst of stepping rebuilds on its plane copy (InPlane), with no
  // copy back and forth; any other world on the grains' arrays.
  void rebuild_neighbours();
  template <bool InPlane>
  void rebuild_neighbours_in();
  // What the force stage does after adding the contact forces to the forces in place
  // (weights): turn the summed n x F_t into torques, and with torques_and_kick give the
  // step's second half kick; or, pending, leave both to the next pass over the grains;
  // or, with the next step's first half, do that pass block by block (drift_ahead).
  enum class Closing { torques, torques_and_kick, pending, drift_ahead };
  // With drift_ahead, a run of up to max_steps evaluations, one per step (the first for the
  // step under way) in one team of threads; the number done (fewer where a step after the
  // first needs a rebuild or a value is past its limit).
  std::uint64_t compute_forces(double history_dt, Closing closing, std::uint64_t max_steps = 1);
  template <class S, class Law>
  std::uint64_t compute_forces_in(const Law& law, double history_dt, Closing closing, std::uint64_t max_steps);
  // Thread `thread` of a team of `team` works on a contiguous run of blocks with about
  // equal pair counts, and on their grains (all grains split evenly before the first list).
  std::pair<std::size_t, std::size_t> thread_blocks(int thread, int team) const;
  std::pair<std::size_t, std::size_t> thread_grains(int thread, int team) const;
  Vec3 weight(double inverse_mass) const {
    return inverse_mass == 0.0 ? Vec3{} : Vec3{0.0, 0.0, -config_.gravity / inverse_mass};
  }
  // Whether the grains are too many for the cache, so that a 3D step fetches ahead what the
  // hardware does not (the partners' forces, the floor grains' heights). Below this, the
  // extra instructions cost more than they save (bench/RESULTS.md).
  bool fetch_ahead_of_cache() const { return grains_.size() >= fetch_ahead_minimum_; }
  void check_finite() const;
  // The first pair in list order whose overlap passes the limit, found by the force stage
  // (before any of its grains moved on).
  struct OverlapExcess {
    std::uint32_t pair = ~std::uint32_t{0};
    double fraction = 0.0;
  };
  [[noreturn]] void report_overlap(const OverlapExcess& excess) const;
  // What the force stage gathers over the grains and pairs, a thread's share or all of it:
  // the largest overlap and the first pair past the limit, the largest squared free
  // displacement and whether every value was finite. Each is a maximum, a first or an
  // "and", so the whole does not depend on how the threads shared the work.
  struct Partial {
    double worst_overlap = 0.0;
    OverlapExcess excess;
    double max_d2 = 0.0;
    bool finite = true;
    void add(const Partial& other) {
      worst_overlap = std::max(worst_overlap, other.worst_overlap);
      if (other.excess.pair < excess.pair) excess = other.excess;
      max_d2 = std::max(max_d2, other.max_d2);
      finite = finite && other.finite;
    }
  };
  // Sector: the images placed from their owners; their forces and torques rotated back
  // onto the owners, then the closing half kick (with then_kick); the post's push on grain i.
  void place_images();
  void fold_images(bool then_kick);
  // Whether grain i's centre is within reach of the post (most grains are not: the test
  // runs for every grain every step, so it stays inline and takes no square root).
  bool near_post(std::size_t i) const {
    const Vec3& x = grains_.position[i];
    const double reach = config_.post_radius + 0.5 * grains_.diameter[i];
    return x.x * x.x + x.y * x.y < reach * reach;
  }
  Vec3 post_force(std::size_t i) const;
  void list_images();
  // Whether the list must be rebuilt after the free grains moved this far at most since it
  // was built: two free grains approach by at most twice that, and pairs with a floor
  // grain carry the floor's excursion in their skin.
  bool needs_rebuild(double max_free_displacement) const { return 2.0 * max_free_displacement >= config_.skin; }

  // A flag per block for the force stage's hand-off between neighbouring threads: it
  // holds the number of the force evaluation whose pairs in that block are done. One
  // cache line each; a copy starts unset.
  struct BlockFlag {
    alignas(64) std::atomic<std::uint64_t> evaluation{0};
    BlockFlag() = default;
    BlockFlag(const BlockFlag&) {}
    BlockFlag& operator=(const BlockFlag&) { return *this; }
    void set(std::uint64_t n) { evaluation.store(n, std::memory_order_release); }
    void wait_for(std::uint64_t n) const;
  };
  // A thread's share of a force evaluation as it leaves it for the others: ready holds
  // the number of the evaluation whose share partial is.
  struct SharedPartial {
    BlockFlag ready;
    Partial partial;
  };

  // The rotation by +sector_angle (the identity without a sector).
  SectorRotation rotation() const { return SectorRotation::by(config_.sector_angle); }

  // A 2D world's hot state in the plane's components only: x and z of positions,
  // velocities, forces and the positions at the last rebuild; y of spins and torques (the
  // others are zero in the plane). The step reads and writes these (2 doubles instead of 3
  // per vector, 1 instead of 3 per spin), so a 2D pile's working set shrinks by about a
  // third (bench/RESULTS.md has what it gained). The rule: the step's hot stages (kick and drift,
  // forces, closing kick, and a rebuild between them) enter the plane, copying grains_ over
  // if it is not current; everything else leaves it first (copying back), so grains_ is what
  // every other function and every caller sees. In the plane, grains_ keeps its properties
  // (diameters, masses, ids, kinds) current; its state arrays keep the right size but stale
  // contents, and so does reference_position_ after a rebuild in the plane; leaving writes
  // them in full (every component off the plane is zero in a 2D world: add_grain makes it
  // so and the step never changes it).
  struct PlanarGrains {
    Array<Vec2> position, velocity, force, reference;
    Array<double> spin, torque;
    Array<double> weight;  // the z component of each grain's weight (the kick's start of its force)
    // As Grains::reorder, for all but the reference positions (a rebuild sets them anew).
    void reorder(const std::vector<std::uint32_t>& order, int threads) {
      permute(order, threads, position, velocity, force, spin, torque, weight);
    }
  };
  void enter_plane();
  void leave_plane();
  // The data of the array the step of this space works on: the plane copy's in 2D, the
  // grains' own in 3D.
  template <int Dimension, class PlaneArray, class GrainArray>
  static auto hot(PlaneArray& in_plane, GrainArray& of_grains) {
    if constexpr (Dimension == 2) return in_plane.data();
    else return of_grains.data();
  }
  // leave_plane() for const members and callers: it changes how the state is held, not
  // the state. Like stepping, not for two threads at once on one world.
  void sync_grains() const {
    if (plane_current_) const_cast<World*>(this)->leave_plane();
  }

  WorldConfig config_;
  std::vector<std::uint32_t> images_;  // indices of the free grains' images (kind image)
  int threads_ = 1;
  std::size_t parallel_minimum_ = kDefaultParallelMinimum;
  std::size_t fetch_ahead_minimum_ = kFetchAheadGrains;
  Grains grains_;
  ContactList contacts_;
  Array<Vec3> reference_position_;  // positions at the last rebuild
  std::vector<std::uint64_t> pending_removal_;
  RemovalTally removed_;
  std::uint64_t next_id_ = 0;
  std::uint64_t steps_ = 0;
  double time_origin_ = 0.0;
  std::uint64_t rebuilds_ = 0;
  bool prepared_ = false;
  bool closing_pending_ = false;  // the last step's torques and closing half kick are not done
  bool drifted_ahead_ = false;    // the next step's first half is done (Closing::drift_ahead)
  bool rebuild_requested_ = true;
  double max_free_displacement_ = 0.0;
  std::vector<BlockFlag> block_done_;
  std::vector<std::vector<BlockVisit>> sweep_orders_;  // each thread's, in the force stage
  std::vector<SharedPartial> shares_;                  // two per thread, in the force stage
  std::uint64_t force_evaluations_ = 0;
  PlanarGrains plane_;
  bool plane_current_ = false;  // plane_ holds the state and grains_ lags behind it
};

}  // namespace pileflow::dem
