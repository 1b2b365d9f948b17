#include "core/job/dem_job.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstring>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <unordered_map>
#include <unordered_set>

#include "core/analysis/slope.h"
#include "core/analysis/surface_profile.h"
#include "core/dem/checkpoint.h"
#include "core/dem/pile.h"
#include "core/job/spec.h"
#include "core/units/units.h"
#include "core/util/build_info.h"

namespace pileflow::job {
namespace {

using Clock = std::chrono::steady_clock;
using dem::ByteReader;
using dem::ByteWriter;
using dem::Vec3;
using dem::World;

// "PFJ3": magic, the id of the build that wrote it, the spec hash, the job state, its world
// (core/dem/checkpoint.cpp, versioned on its own), and an FNV-1a 64 checksum of everything
// before it. FNV-1a detects every single-byte change with certainty (each step XORs a byte
// into the state and multiplies by an odd constant, a bijection mod 2^64), and the length
// check every cut. Formats 1 and 2 (no build id, no checksum) are refused by name; a
// refused checkpoint starts the job over.
constexpr std::uint32_t kCheckpointMagic = 0x334a4650;
constexpr std::uint32_t kCheckpointMagicFormat2 = 0x324a4650;
constexpr std::uint32_t kCheckpointMagicFormat1 = 0x314a4650;

enum class Phase : std::uint8_t { settling, vibrating };

enum class ActionKind : std::uint8_t { ramp_done, sample, window_start, window_end, snapshot };

struct Action {
  double t_s;  // laboratory time after the ramp
  ActionKind kind;
  std::size_t index;
};

// Everything a run needs to continue exactly where it stopped.
struct JobState {
  Phase phase = Phase::settling;
  double below_since = -1.0;  // core time the kinetic energy first stayed below threshold
  double settle_start = 0.0;  // core time settling began
  std::size_t next_action = 0;
  std::uint64_t grain_steps = 0;
  double stepping_s = 0.0;  // wall time spent in the stepping loop
  std::uint64_t removed_reported = 0;
  DemRecord record;
  std::optional<World> world;
};

units::LabScale scale_of(const proto::JobSpec& spec) {
  return {spec.grain_diameter_mm(), spec.grain_mass_g(), spec.gravity_mm_s2()};
}

analysis::Geometry geometry_of(const proto::JobSpec& spec) {
  return spec.dimension() == 2 ? analysis::Geometry::planar : analysis::Geometry::axisymmetric;
}

analysis::ProfileGrid profile_grid(const proto::JobSpec& spec) {
  analysis::ProfileGrid grid =
      analysis::pile_profile_grid(geometry_of(spec), spec.disk_radius_mm(), spec.grain_diameter_mm());
  grid.wall_radius_mm = sector_post_radius_mm(spec);  // 0 for the whole disk
  return grid;
}

double lab_time(const World& world, const units::LabScale& scale) {
  return scale.time_to_lab(world.time() - world.config().floor.phase_origin);
}

// The whole disk's volume in mm^3 (area in mm^2 in 2D) of one core unit of grain volume:
// d^dimension, times the wedges that make the disk for a sector, whose grains stand for
// all of them, so that volumes compare with the profile's over the disk (mass balance).
double disk_mm3_per_core_volume(const proto::JobSpec& spec) {
  return std::pow(spec.grain_diameter_mm(), spec.dimension()) * sectors_in_disk(spec);
}

std::size_t real_grain_count(const World& world) {
  const auto& kind = world.grains().kind;
  return static_cast<std::size_t>(std::count_if(kind.begin(), kind.end(), [](dem::GrainKind k) { return !dem::is_image(k); }));
}

// A grain that left a sector's wedge through one face between two frames came back
// through the other, rotated by the angle: b's position is turned back to where the grain
// would be without the wrap (the turn of +-angle, or none, that brings it nearest a's), so
// that b - a is its displacement.
void undo_face_crossings(const analysis::GrainFrame& a, analysis::GrainFrame& b, double angle) {
  std::unordered_map<std::uint64_t, std::size_t> index_in_a;
  for (std::size_t k = 0; k < a.id.size(); ++k) index_in_a.emplace(a.id[k], k);
  const dem::SectorRotation turns[2] = {dem::SectorRotation::by(angle), dem::SectorRotation::by(-angle)};
  for (std::size_t k = 0; k < b.id.size(); ++k) {
    const auto it = index_in_a.find(b.id[k]);
    if (it == index_in_a.end()) continue;
    const Vec3 from{a.x[it->second], a.y[it->second], a.z[it->second]};
    Vec3 best{b.x[k], b.y[k], b.z[k]};
    double best_d2 = dot(best - from, best - from);
    for (const auto& turn : turns) {
      const Vec3 turned = turn(Vec3{b.x[k], b.y[k], b.z[k]});
      const double d2 = dot(turned - from, turned - from);
      if (d2 < best_d2) best = turned, best_d2 = d2;
    }
    b.x[k] = best.x;
    b.y[k] = best.y;
  }
}

// Free grains in laboratory units; `keep` selects a subset.
template <class Keep>
analysis::GrainFrame frame_of(const World& world, const units::LabScale& scale, Keep keep) {
  analysis::GrainFrame frame;
  frame.t_s = lab_time(world, scale);
  const dem::Grains& g = world.grains();
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (g.kind[i] != dem::GrainKind::free || !keep(i)) continue;
    frame.id.push_back(g.id[i]);
    frame.x.push_back(scale.length_to_lab(g.position[i].x));
    frame.y.push_back(scale.length_to_lab(g.position[i].y));
    frame.z.push_back(scale.length_to_lab(g.position[i].z));
    frame.d.push_back(scale.length_to_lab(g.diameter[i]));
  }
  return frame;
}

std::vector<double> profile_now(const World& world, const proto::JobSpec& spec, const units::LabScale& scale) {
  const auto frame = frame_of(world, scale, [](std::size_t) { return true; });
  return analysis::pile_profile(frame, profile_grid(spec), spec.grain_diameter_mm());
}

// The vibration schedule after the ramp, in time order (SPEC §6.3, §7).
std::vector<Action> schedule(const proto::JobSpec& spec) {
  std::vector<Action> actions;
  actions.push_back({0.0, ActionKind::ramp_done, 0});
  const double duration = spec.duration_s();
  const auto samples = static_cast<std::size_t>(std::floor(duration * spec.sample_rate_hz() + 1e-9));
  for (std::size_t k = 0; k <= samples; ++k) {
    actions.push_back({static_cast<double>(k) / spec.sample_rate_hz(), ActionKind::sample, k});
  }
  const double window = velocity_window_s(spec);
  std::size_t n = 0;
  for (double t_n = 0.1; t_n + window <= duration + 1e-12; t_n = 0.1 * std::pow(std::sqrt(2.0), ++n)) {
    actions.push_back({t_n, ActionKind::window_start, n});
    actions.push_back({t_n + window, ActionKind::window_end, n});
  }
  const auto snapshots = snapshot_times_s(spec);
  for (std::size_t k = 0; k < snapshots.size(); ++k) actions.push_back({snapshots[k], ActionKind::snapshot, k});
  std::stable_sort(actions.begin(), actions.end(), [](const Action& a, const Action& b) {
    return a.t_s != b.t_s ? a.t_s < b.t_s : static_cast<int>(a.kind) < static_cast<int>(b.kind);
  });
  return actions;
}

void put_frame(ByteWriter& out, const analysis::GrainFrame& f) {
  out.put(f.t_s);
  out.put_vector(f.id);
  out.put_vector(f.x);
  out.put_vector(f.y);
  out.put_vector(f.z);
  out.put_vector(f.d);
}

analysis::GrainFrame get_frame(ByteReader& in) {
  analysis::GrainFrame f;
  f.t_s = in.get<double>();
  f.id = in.get_vector<std::uint64_t>();
  f.x = in.get_vector<double>();
  f.y = in.get_vector<double>();
  f.z = in.get_vector<double>();
  f.d = in.get_vector<double>();
  return f;
}

std::string encode(const JobState& s, const std::string& hash) {
  ByteWriter out;
  out.put(kCheckpointMagic);
  out.put_string(util::build_id());
  out.put_string(hash);
  out.put(s.phase);
  out.put(s.below_since);
  out.put(s.settle_start);
  out.put(s.next_action);
  out.put(s.grain_steps);
  out.put(s.stepping_s);
  out.put(s.removed_reported);
  const DemRecord& r = s.record;
  out.put(r.series.grid);
  out.put_vector(r.series.t_s);
  out.put<std::uint64_t>(r.series.h_mm.size());
  for (const auto& h : r.series.h_mm) out.put_vector(h);
  out.put<std::uint64_t>(r.velocity_windows.size());
  for (const auto& w : r.velocity_windows) {
    put_frame(out, w.a);
    put_frame(out, w.b);
    out.put_vector(w.h_a_mm);
    out.put_vector(w.h_b_mm);
  }
  out.put_vector(r.settled_profile_mm);
  out.put(r.repose_slope);
  out.put(r.settled);
  out.put(r.settle_time_s);
  out.put(r.grains_initial);
  out.put(r.initial_grain_volume_mm3);
  out.put_vector(r.removed_volume_at_sample_mm3);
  dem::WorldCodec::write(*s.world, out);
  std::string bytes = out.take();
  const std::uint64_t checksum = fnv1a64(bytes.data(), bytes.size());
  bytes.append(reinterpret_cast<const char*>(&checksum), sizeof checksum);
  return bytes;
}

// What a checkpoint of this spec can hold, from the spec alone: the decoder checks every
// count, enum and configuration against it before allocating or trusting anything.
struct CheckpointBounds {
  std::string spec_hash;
  analysis::ProfileGrid grid;
  dem::WorldConfig config;  // as build() makes it; the floor's ramp is set later
  std::vector<Action> actions;
};

[[noreturn]] void refuse(const std::string& why) { throw CheckpointRefused(why); }

void check_frame(const analysis::GrainFrame& f) {
  const std::size_t n = f.id.size();
  if (f.x.size() != n || f.y.size() != n || f.z.size() != n || f.d.size() != n) {
    refuse("a velocity frame's arrays differ in length");
  }
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

JobState decode_state(ByteReader& in, const CheckpointBounds& bounds, int threads) {
  JobState s;
  const auto phase = in.get<std::uint8_t>();
  if (phase > static_cast<std::uint8_t>(Phase::vibrating)) refuse("unknown phase " + std::to_string(phase));
  s.phase = static_cast<Phase>(phase);
  s.below_since = in.get<double>();
  s.settle_start = in.get<double>();
  s.next_action = in.get<std::size_t>();
  s.grain_steps = in.get<std::uint64_t>();
  s.stepping_s = in.get<double>();
  s.removed_reported = in.get<std::uint64_t>();
  if (s.next_action > bounds.actions.size() || (s.phase == Phase::settling && s.next_action != 0)) {
    refuse("next action " + std::to_string(s.next_action) + " of " + std::to_string(bounds.actions.size()));
  }
  // The samples and windows taken so far follow from the schedule and next_action.
  std::size_t samples = 0, windows = 0;
  for (std::size_t k = 0; k < s.next_action; ++k) {
    samples += bounds.actions[k].kind == ActionKind::sample;
    windows += bounds.actions[k].kind == ActionKind::window_start;
  }
  DemRecord& r = s.record;
  r.series.grid = in.get<analysis::ProfileGrid>();  // a scoped enum: any stored value is representable
  if (r.series.grid.geometry != bounds.grid.geometry || !same_bits(r.series.grid.r0_mm, bounds.grid.r0_mm) ||
      !same_bits(r.series.grid.pitch_mm, bounds.grid.pitch_mm) || r.series.grid.size != bounds.grid.size ||
      !same_bits(r.series.grid.wall_radius_mm, bounds.grid.wall_radius_mm)) {
    refuse("the profile grid differs from the spec's");
  }
  const std::size_t bins = bounds.grid.size;
  r.series.t_s = in.get_vector<double>();
  if (r.series.t_s.size() != samples) refuse("sample times do not match the schedule");
  r.series.h_mm.resize(in.get_count(samples));
  if (r.series.h_mm.size() != samples) refuse("profile count does not match the schedule");
  for (auto& h : r.series.h_mm) {
    h = in.get_vector<double>();
    if (h.size() != bins) refuse("a profile has the wrong number of bins");
  }
  r.velocity_windows.resize(in.get_count(windows));
  if (r.velocity_windows.size() != windows) refuse("velocity window count does not match the schedule");
  for (std::size_t k = 0; k < r.velocity_windows.size(); ++k) {
    VelocityWindow& w = r.velocity_windows[k];
    w.a = get_frame(in);
    w.b = get_frame(in);
    w.h_a_mm = in.get_vector<double>();
    w.h_b_mm = in.get_vector<double>();
    check_frame(w.a);
    check_frame(w.b);
    if (w.h_a_mm.size() != bins || (!w.h_b_mm.empty() && w.h_b_mm.size() != bins)) {
      refuse("a velocity window's profile has the wrong number of bins");
    }
  }
  r.settled_profile_mm = in.get_vector<double>();
  if (!r.settled_profile_mm.empty() && r.settled_profile_mm.size() != bins) refuse("the settled profile has the wrong size");
  r.repose_slope = in.get<double>();
  r.settled = in.get_bool();
  r.settle_time_s = in.get<double>();
  r.grains_initial = in.get<std::uint64_t>();
  r.initial_grain_volume_mm3 = in.get<double>();
  r.removed_volume_at_sample_mm3 = in.get_vector<double>();
  if (r.removed_volume_at_sample_mm3.size() != samples) refuse("removed volumes do not match the samples");
  s.world.emplace(dem::WorldCodec::read(in, threads));
  const dem::WorldConfig& got = s.world->config();
  const dem::WorldConfig& want = bounds.config;
  if (got.dimension != want.dimension || !dem::same_bits(got.law, want.law) || !same_bits(got.dt, want.dt) || !same_bits(got.gravity, want.gravity) || !same_bits(got.skin, want.skin) ||
      !same_bits(got.removal_radius, want.removal_radius) || !same_bits(got.removal_depth, want.removal_depth) || !same_bits(got.sector_angle, want.sector_angle) ||
      !same_bits(got.post_radius, want.post_radius) ||
      !same_bits(got.max_overlap_fraction, want.max_overlap_fraction) ||
      !same_bits(got.floor.amplitude, want.floor.amplitude) ||
      !same_bits(got.floor.angular_frequency, want.floor.angular_frequency)) {
    refuse("the world's configuration differs from the spec's");
  }
  // Settling: the ramp lies in the future. Vibrating: it began at a finite time, and t = 0
  // is its end (SPEC §5).
  const dem::FloorMotion& floor = got.floor;
  const bool ramp_ok = s.phase == Phase::settling
                           ? floor.ramp_start == std::numeric_limits<double>::infinity()
                           : std::isfinite(floor.ramp_start) && std::isfinite(floor.ramp_duration) &&
                                 floor.ramp_duration >= 0.0 && floor.phase_origin == floor.ramp_start + floor.ramp_duration;
  if (!ramp_ok) refuse("the floor's ramp does not match the phase");
  if (!in.done()) refuse("trailing bytes");
  return s;
}

JobState decode(const std::string& bytes, const CheckpointBounds& bounds, int threads, bool verify_checksum = true) {
  constexpr std::size_t kChecksum = sizeof(std::uint64_t);
  if (bytes.size() < sizeof(std::uint32_t) + kChecksum) refuse("too short (" + std::to_string(bytes.size()) + " bytes)");
  ByteReader in(std::string_view(bytes).substr(0, bytes.size() - kChecksum));
  try {
    const auto magic = in.get<std::uint32_t>();
    if (magic == kCheckpointMagicFormat1 || magic == kCheckpointMagicFormat2) {
      refuse("written in job checkpoint format " + std::string(magic == kCheckpointMagicFormat1 ? "1" : "2") +
             " by an older pileflow; this build reads format 3 only");
    }
    if (magic != kCheckpointMagic) refuse("not a pileflow job checkpoint");
    std::uint64_t stored = 0;
    std::memcpy(&stored, bytes.data() + bytes.size() - kChecksum, kChecksum);
    if (verify_checksum && fnv1a64(bytes.data(), bytes.size() - kChecksum) != stored) {
      refuse("corrupt or cut (checksum mismatch)");
    }
    const std::string writer = in.get_string();
    if (writer != util::build_id()) refuse("written by another build (" + writer + "); this is " + util::build_id());
    if (in.get_string() != bounds.spec_hash) refuse("belongs to a different job spec");
    return decode_state(in, bounds, threads);
  } catch (const CheckpointRefused&) {
    throw;
  } catch (const std::exception& e) {
    refuse(e.what());
  }
}

// Build (SPEC §5, §6.1): floor, random fill, relaxed; gravity on, floor still.
dem::WorldConfig world_config(const proto::JobSpec& spec) {
  const units::LabScale scale = scale_of(spec);
  dem::WorldConfig config;
  config.dimension = static_cast<int>(spec.dimension());
  config.skin = dem::WorldConfig::default_skin(config.dimension);
  config.law = dem::derive_contact_law(contact_parameters(spec));
  config.dt = dem::collision_time(config.law) / spec.dt_fraction();
  config.gravity = 1.0;
  const double radius = scale.length_to_core(spec.disk_radius_mm());
  config.removal_radius = radius;
  config.floor.amplitude = scale.length_to_core(spec.amplitude_mm());
  config.floor.angular_frequency = 2.0 * std::numbers::pi * scale.frequency_to_core(spec.frequency_hz());
  // Under the floor (its grains' centres at z = -1/2, moving by A): two diameters plus the
  // excursion down, where no grain can be that is still on the disk.
  config.removal_depth = 2.0 + config.floor.max_excursion();
  // Placeholder ramp far in the future until settling ends (then set for real).
  config.floor.ramp_start = std::numeric_limits<double>::infinity();
  config.sector_angle = sector_angle(spec);
  config.post_radius = scale.length_to_core(sector_post_radius_mm(spec));
  return config;
}

CheckpointBounds checkpoint_bounds(const proto::JobSpec& spec) {
  return {spec_hash(spec), profile_grid(spec), world_config(spec), schedule(spec)};
}

JobState build(const proto::JobSpec& spec, const RunOptions& options) {
  const int threads = options.threads;
  const units::LabScale scale = scale_of(spec);
  const dem::WorldConfig config = world_config(spec);
  const double radius = scale.length_to_core(spec.disk_radius_mm());

  JobState s;
  s.world.emplace(config, threads);
  s.world->set_parallel_minimum(options.parallel_minimum);
  // A sector's floor keeps out of reach of both faces and runs under the post's edge.
  dem::build_floor(*s.world, radius, scale.length_to_core(sector_floor_inner_mm(spec)));
  dem::Rng rng(spec.seed());
  dem::FillSpec fill;
  fill.radius = radius;
  fill.slope = spec.initial_slope();
  fill.packing_fraction = spec.fill_fraction();
  fill.min_diameter = spec.min_diameter_ratio();
  fill.sector_angle = config.sector_angle;
  fill.post_radius = config.post_radius;
  dem::fill_pile(*s.world, fill, rng);
  s.record.grains_initial = s.world->free_grain_count();
  const double unit_volume = disk_mm3_per_core_volume(spec);
  for (std::size_t i = 0; i < s.world->grains().size(); ++i) {
    if (s.world->grains().kind[i] != dem::GrainKind::free) continue;
    s.record.initial_grain_volume_mm3 += s.world->grain_volume(s.world->grains().diameter[i]) * unit_volume;
  }
  s.record.series.grid = profile_grid(spec);
  return s;
}

class Runner {
 public:
  Runner(const proto::JobSpec& spec, const Hooks& hooks, const RunOptions& options)
      : spec_(spec), hooks_(hooks), options_(options), scale_(scale_of(spec)), hash_(spec_hash(spec)),
        actions_(schedule(spec)), last_checkpoint_(Clock::now()) {
    checkpoint_every_ = hooks.checkpoint_every.count() > 0
                            ? hooks.checkpoint_every
                            : std::chrono::duration<double>(spec.checkpoint_every_s());
  }

  DemRecord run() {
    bool resumed = false;
    if (options_.resume != nullptr) {
      try {
        state_ = decode(*options_.resume, checkpoint_bounds(spec_), options_.threads);
        resumed = true;
      } catch (const CheckpointRefused& e) {
        // Never resume from bytes that might not continue this run exactly: start over.
        if (hooks_.event) hooks_.event({"warning", std::string(e.what()) + "; starting over", 0.0});
      }
    }
    if (resumed) {
      state_.world->set_parallel_minimum(options_.parallel_minimum);
      note("resumed", "resumed from checkpoint at t = " + std::to_string(lab_time(*state_.world, scale_)) + " s");
    } else {
      progress(0.0, "build");
      state_ = build(spec_, options_);
      note("built", std::to_string(state_.record.grains_initial) + " grains filled");
      state_.settle_start = state_.world->time();
    }
    if (state_.phase == Phase::settling) settle();
    vibrate();
    DemRecord record = std::move(state_.record);
    const World& world = *state_.world;
    record.grains_removed = world.removed().count;
    record.removed_volume_mm3 = world.removed().volume * disk_mm3_per_core_volume(spec_);
    record.steps = world.steps();
    record.grain_steps = state_.grain_steps;
    record.stepping_s = state_.stepping_s;
    record.simulated_s = scale_.time_to_lab(world.time());
    record.state_hash = world.state_hash();
    return record;
  }

 private:
  // Steps to the step nearest core_t. With `pollable`, it checks for cancel, interrupt
  // and checkpoints every 0.01 s simulated on the way: where the stepping is split does
  // not change it, so a checkpoint taken there resumes exactly.
  void advance(double core_t, bool pollable) {
    World& world = *state_.world;
    const double target = core_t - 0.5 * world.config().dt;
    const double chunk = scale_.time_to_core(0.01);
    while (world.time() < target) {
      if (pollable) poll();
      const std::uint64_t before = world.steps();
      // Every grain stepped (floor grains included), a sector's images not: they are copies.
      const std::size_t grains = real_grain_count(world);
      const auto stepping_start = Clock::now();
      world.advance_to(pollable ? std::min(target, world.time() + chunk) : target);
      state_.stepping_s += std::chrono::duration<double>(Clock::now() - stepping_start).count();
      state_.grain_steps += (world.steps() - before) * grains;
      if (pollable) {
        const double done_s = spec_.ramp_s() + lab_time(world, scale_);
        progress(0.2 + 0.78 * std::clamp(done_s / (spec_.ramp_s() + spec_.duration_s()), 0.0, 1.0),
                 lab_time(world, scale_) < 0.0 ? "ramp" : "vibrate");
      }
    }
  }

  // SPEC §6.2: settled once the kinetic energy per grain stayed below settle_energy for
  // settle_hold_s, checked every 1/10 of the hold time (at least every 0.5 core units).
  void settle() {
    World& world = *state_.world;
    const double hold = scale_.time_to_core(spec_.settle_hold_s());
    const double limit = state_.settle_start + scale_.time_to_core(spec_.settle_max_s());
    const double check = std::max(std::min(0.1 * hold, 0.5), 50.0 * world.config().dt);
    bool settled = false;
    while (!settled && world.time() < limit) {
      poll();
      advance(world.time() + check, false);
      const double t = world.time();
      if (world.kinetic_energy_per_free_grain() < spec_.settle_energy()) {
        if (state_.below_since < 0.0) state_.below_since = t;
        settled = t - state_.below_since >= hold;
      } else {
        state_.below_since = -1.0;
      }
      progress(0.02 + 0.18 * (t - state_.settle_start) / (limit - state_.settle_start), "settle");
    }
    DemRecord& r = state_.record;
    r.settled = settled;
    r.settle_time_s = scale_.time_to_lab(world.time() - state_.settle_start);
    r.settled_profile_mm = profile_now(world, spec_, scale_);
    const double radius = spec_.disk_radius_mm();
    r.repose_slope = analysis::repose_slope_of(r.series.grid, r.settled_profile_mm, radius);
    if (!settled) {
      note("warning", "pile did not settle within settle_max_s = " + std::to_string(spec_.settle_max_s()) +
                          " s (kinetic energy per grain " + std::to_string(world.kinetic_energy_per_free_grain()) +
                          "); vibrating anyway");
    }
    note("settled", "repose slope " + std::to_string(r.repose_slope) + " after " + std::to_string(r.settle_time_s) +
                        " s; " + std::to_string(world.free_grain_count()) + " grains on the disk");
    // The ramp starts now; t = 0 is its end (SPEC §5).
    dem::FloorMotion& floor = world.mutable_config().floor;
    floor.ramp_start = world.time();
    floor.ramp_duration = scale_.time_to_core(spec_.ramp_s());
    floor.phase_origin = floor.ramp_start + floor.ramp_duration;
    if (hooks_.settled) hooks_.settled(world);
    state_.phase = Phase::vibrating;
    maybe_checkpoint(true);
  }

  void vibrate() {
    const double origin = state_.world->config().floor.phase_origin;
    while (state_.next_action < actions_.size()) {
      poll();
      const Action& action = actions_[state_.next_action];
      advance(origin + scale_.time_to_core(action.t_s), true);
      perform(action);
      ++state_.next_action;
      report_removals();
    }
  }

  void perform(const Action& action) {
    World& world = *state_.world;
    DemRecord& r = state_.record;
    switch (action.kind) {
      case ActionKind::ramp_done:
        note("ramp_done", "vibration at full amplitude: Gamma = " + std::to_string(gamma()) +
                              ", v_vib = " + std::to_string(v_vib_mm_s(spec_)) + " mm/s");
        return;
      case ActionKind::sample:
        r.series.t_s.push_back(lab_time(world, scale_));
        r.series.h_mm.push_back(profile_now(world, spec_, scale_));
        r.removed_volume_at_sample_mm3.push_back(world.removed().volume * disk_mm3_per_core_volume(spec_));
        return;
      case ActionKind::window_start: {
        VelocityWindow w;
        const auto radii = analysis_radii_mm(spec_);
        const double reach = 0.5 * spec_.column_width_mm() + 3.0 * spec_.grain_diameter_mm();
        const dem::Grains& g = world.grains();
        const bool planar = spec_.dimension() == 2;
        w.a = frame_of(world, scale_, [&](std::size_t i) {
          const Vec3& x = g.position[i];
          const double r = scale_.length_to_lab(planar ? std::fabs(x.x) : std::hypot(x.x, x.y));
          return std::any_of(radii.begin(), radii.end(), [&](double ra) { return std::fabs(r - ra) <= reach; });
        });
        w.h_a_mm = profile_now(world, spec_, scale_);
        r.velocity_windows.push_back(std::move(w));
        return;
      }
      case ActionKind::snapshot:
        if (hooks_.snapshot) hooks_.snapshot(snapshot_of(world, static_cast<std::uint32_t>(action.index)));
        return;
      case ActionKind::window_end: {
        VelocityWindow& w = r.velocity_windows.at(action.index);
        const std::unordered_set<std::uint64_t> ids(w.a.id.begin(), w.a.id.end());
        const dem::Grains& g = world.grains();
        w.b = frame_of(world, scale_, [&](std::size_t i) { return ids.count(g.id[i]) > 0; });
        if (world.config().sector_angle != 0.0) undo_face_crossings(w.a, w.b, world.config().sector_angle);
        w.h_b_mm = profile_now(world, spec_, scale_);
        return;
      }
    }
  }

  interop::GrainSnapshot snapshot_of(const World& world, std::uint32_t index) const {
    interop::GrainSnapshot s;
    s.index = index;
    s.step = world.steps();
    s.t_s = lab_time(world, scale_);
    const dem::Grains& g = world.grains();
    const double v = scale_.velocity_to_lab(1.0);
    const double w = 1.0 / scale_.time_to_lab(1.0);  // rad per core time unit -> rad/s
    for (std::size_t i = 0; i < g.size(); ++i) {
      if (dem::is_image(g.kind[i])) continue;  // a sector's images are copies of real grains
      s.id.push_back(g.id[i]);
      s.floor.push_back(g.kind[i] == dem::GrainKind::floor ? 1 : 0);
      s.x.push_back(scale_.length_to_lab(g.position[i].x));
      s.y.push_back(scale_.length_to_lab(g.position[i].y));
      s.z.push_back(scale_.length_to_lab(g.position[i].z));
      s.vx.push_back(g.velocity[i].x * v);
      s.vy.push_back(g.velocity[i].y * v);
      s.vz.push_back(g.velocity[i].z * v);
      s.wx.push_back(g.spin[i].x * w);
      s.wy.push_back(g.spin[i].y * w);
      s.wz.push_back(g.spin[i].z * w);
      s.diameter.push_back(scale_.length_to_lab(g.diameter[i]));
    }
    return s;
  }

  double gamma() const { return job::gamma(spec_); }

  void report_removals() {
    const std::uint64_t removed = state_.world->removed().count;
    if (removed >= state_.removed_reported + 50 || (removed > state_.removed_reported &&
                                                     state_.next_action == actions_.size())) {
      note("removed", std::to_string(removed) + " grains have left the disk");
      state_.removed_reported = removed;
    }
  }

  void poll() {
    if (hooks_.cancelled && hooks_.cancelled()) throw Cancelled();
    const bool interrupt = hooks_.interrupted && hooks_.interrupted();
    maybe_checkpoint(interrupt);
    if (interrupt) throw Interrupted();
  }

  void maybe_checkpoint(bool now) {
    if (!hooks_.checkpoint) return;
    const auto t = Clock::now();
    if (!now && t - last_checkpoint_ < checkpoint_every_) return;
    // The receiver of the bytes logs where it put them.
    hooks_.checkpoint(encode(state_, hash_));
    last_checkpoint_ = t;
  }

  void note(const std::string& kind, const std::string& message) {
    if (hooks_.event) hooks_.event({kind, message, lab_time(*state_.world, scale_)});
  }

  void progress(double fraction, const std::string& stage) {
    if (!hooks_.progress) return;
    const auto t = Clock::now();
    if (t - last_progress_ < std::chrono::milliseconds(200) && fraction < 1.0) return;
    last_progress_ = t;
    const double sim = state_.world ? lab_time(*state_.world, scale_) : 0.0;
    hooks_.progress({std::clamp(fraction, 0.0, 1.0), stage, sim});
  }

  const proto::JobSpec& spec_;
  const Hooks& hooks_;
  const RunOptions& options_;
  units::LabScale scale_;
  std::string hash_;
  std::vector<Action> actions_;
  JobState state_;
  Clock::time_point last_checkpoint_;
  Clock::time_point last_progress_{};
  std::chrono::duration<double> checkpoint_every_{};
};

}  // namespace

CheckpointRefused::CheckpointRefused(const std::string& why) : std::runtime_error("checkpoint refused: " + why) {}

void check_checkpoint(const std::string& bytes, const proto::JobSpec& spec, bool verify_checksum) {
  (void)decode(bytes, checkpoint_bounds(spec), 1, verify_checksum);
}

std::vector<double> snapshot_times_s(const proto::JobSpec& spec) {
  std::vector<double> times;
  const double every = spec.snapshot_every_s();
  if (spec.model() != proto::MODEL_DEM || !(every > 0.0)) return times;
  const auto frames = static_cast<std::size_t>(std::floor(spec.duration_s() / every + 1e-9));
  for (std::size_t k = 0; k <= frames; ++k) times.push_back(static_cast<double>(k) * every);
  return times;
}

double velocity_window_s(const proto::JobSpec& spec) {
  // Whole vibration periods so the shaking cancels (SPEC §7.5); 0.1 s without vibration.
  return spec.frequency_hz() > 0.0 ? static_cast<double>(spec.velocity_periods()) / spec.frequency_hz() : 0.1;
}

DemRecord run_dem(const proto::JobSpec& spec, const Hooks& hooks, const RunOptions& options) {
  Runner runner(spec, hooks, options);
  return runner.run();
}

}  // namespace pileflow::job
