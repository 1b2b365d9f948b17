#include "core/interop/lammps_input.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace pileflow::interop {
namespace {

using dem::GrainKind;
using dem::Vec3;

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// A number inside a LAMMPS expression (negative ones in parentheses).
std::string term(double v) {
  std::string out = num(v);
  if (v < 0.0) {
    out.insert(out.begin(), '(');
    out.push_back(')');
  }
  return out;
}

// Our (x, y, z) in LAMMPS coordinates: 3D unchanged; 2D (x, z) -> (X, Y), out of plane
// Z = -y so that the frame stays right-handed (spin about our y is spin -w_y about Z).
Vec3 to_lammps(const Vec3& v, int dimension) { return dimension == 2 ? Vec3{v.x, v.z, -v.y} : v; }

// Our floor motion in script time tau = t - time_origin.
struct ScriptFloor {
  double amplitude, omega, ramp_start, ramp_duration, phase_origin;
  bool ramp_done_at_start() const { return ramp_duration <= 0.0 ? ramp_start <= 0.0 : ramp_start + ramp_duration <= 0.0; }
};

ScriptFloor script_floor(const LammpsScene& s) {
  const auto& f = s.config.floor;
  return {f.amplitude, f.angular_frequency, f.ramp_start - s.time_origin, f.ramp_duration,
          f.phase_origin - s.time_origin};
}

}  // namespace

LammpsScene scene_of(const dem::World& world) {
  LammpsScene s;
  s.dimension = world.config().dimension;
  s.config = world.config();
  s.time_origin = world.time();
  const dem::Grains& g = world.grains();
  for (std::size_t i = 0; i < g.size(); ++i) {
    const bool floor = g.kind[i] == GrainKind::floor;
    // Floor grains at their resting height: the floor motion displaces them from there.
    s.position.push_back(floor ? Vec3{g.position[i].x, g.position[i].y, g.floor_base_z[i]} : g.position[i]);
    s.velocity.push_back(g.velocity[i]);
    s.spin.push_back(g.spin[i]);
    s.diameter.push_back(g.diameter[i]);
    s.id.push_back(g.id[i] + 1);  // LAMMPS ids start at 1
    s.kind.push_back(g.kind[i]);
  }
  return s;
}

std::string lammps_data(const LammpsScene& scene) {
  const int dim = scene.dimension;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (const auto& p : scene.position) {
    const Vec3 q = to_lammps(p, dim);
    const double c[3] = {q.x, q.y, q.z};
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], c[k]), hi[k] = std::max(hi[k], c[k]);
  }
  // Shrink-wrapped sides get a margin; the side below the floor is fixed at 3 d under the
  // floor's centres so that grains which fell off the disk are also lost there.
  const int vertical = dim == 2 ? 1 : 2;
  std::ostringstream out;
  out << "pileflow scene exported for LAMMPS (core units d = m = g = 1)\n\n";
  out << scene.position.size() << " atoms\n2 atom types\n\n";
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    double a = lo[k] - 2.0, b = hi[k] + 2.0;
    if (k == vertical) a = -0.5 - 3.0;
    if (dim == 2 && k == 2) a = -0.5, b = 0.5;
    out << num(a) << ' ' << num(b) << ' ' << names[k] << "lo " << names[k] << "hi\n";
  }
  const auto id = [&](std::size_t i) { return scene.id.empty() ? i + 1 : scene.id[i]; };
  out << "\nAtoms # sphere\n\n";
  for (std::size_t i = 0; i < scene.position.size(); ++i) {
    const double d = scene.diameter[i];
    const double r = 0.5 * d;
    // Our mass (SPEC §2); LAMMPS sets rmass = density * 4/3 pi r^3 in 2D and 3D alike.
    const double mass = dim == 2 ? d * d : d * d * d;
    const double density = mass / (4.0 * std::numbers::pi / 3.0 * r * r * r);
    const Vec3 q = to_lammps(scene.position[i], dim);
    out << id(i) << ' ' << (scene.kind[i] == GrainKind::floor ? 2 : 1) << ' ' << num(d) << ' ' << num(density) << ' '
        << num(q.x) << ' ' << num(q.y) << ' ' << num(q.z) << '\n';
  }
  out << "\nVelocities\n\n";
  const double floor_speed = scene.config.floor.velocity(scene.time_origin);
  for (std::size_t i = 0; i < scene.position.size(); ++i) {
    const bool floor = scene.kind[i] == GrainKind::floor;
    // Floor grains start with the floor velocity dz_b/dt at the data file's instant, as ours.
    const Vec3 v = to_lammps(floor ? Vec3{0.0, 0.0, floor_speed} : scene.velocity[i], dim);
    const Vec3 w = to_lammps(floor ? Vec3{} : scene.spin[i], dim);
    out << id(i) << ' ' << num(v.x) << ' ' << num(v.y) << ' ' << num(v.z) << ' ' << num(w.x) << ' ' << num(w.y)
        << ' ' << num(w.z) << '\n';
  }
  return out.str();
}

std::string lammps_input(const LammpsScene& scene, const LammpsRunOptions& options) {
  const int dim = scene.dimension;
  const auto& c = scene.config;
  // The linear law has its LAMMPS counterparts (gran/hooke/history, granular hooke);
  // Hertz-Mindlin's damping differs from LAMMPS's (docs/interop.md), so it is not exported.
  const auto* law = std::get_if<dem::LinearLaw>(&c.law);
  if (law == nullptr) {
    throw std::invalid_argument("LAMMPS export: the " + std::string(dem::law_info(c.law).name) +
                                " contact law is not exported; allowed: linear");
  }
  // LAMMPS has no periodicity in an angle.
  if (c.sector_angle != 0.0) {
    throw std::invalid_argument("LAMMPS export: a periodic sector (sector_deg) is not exported; allowed: the whole disk "
                                "(sector_deg = 0)");
  }
  const ScriptFloor floor = script_floor(scene);
  std::ostringstream in;
  in << "# generated by pileflow: the same scene as the pileflow run (docs/interop.md lists the differences)\n";
  in << "units lj\natom_style sphere\ndimension " << dim << "\n";
  in << (dim == 2 ? "boundary m fm p\n" : "boundary m m fm\n");
  in << "comm_modify vel yes\n";
  in << "read_data " << options.data_file << "\n";
  in << "neighbor " << num(options.skin) << " bin\n";
  in << "neigh_modify delay 0 every 1 check yes exclude type 2 2\n";
  if (options.style == "hooke/history") {
    // gamma_n: m_eff gamma_n = eta_n for two largest grains (m_eff = m/2 = 0.5).
    in << "pair_style gran/hooke/history " << num(law->normal_stiffness) << ' ' << num(law->tangential_stiffness)
       << ' ' << num(law->normal_damping / 0.5) << " 0.0 " << num(law->friction) << " 0\n";
    in << "pair_coeff * *\n";
  } else {
    // SPEC §3: F_n = k_n delta - eta_n v_n (one eta_n for every pair), tangential spring
    // k_t without damping, Coulomb cap mu_m.
    in << "pair_style granular\n";
    in << "pair_coeff * * hooke " << num(law->normal_stiffness) << ' ' << num(law->normal_damping)
       << " damping velocity tangential linear_history " << num(law->tangential_stiffness) << " 0.0 "
       << num(law->friction) << "\n";
  }
  in << "group free type 1\ngroup floor type 2\n";
  in << "fix integrate free nve/sphere" << (dim == 2 ? " disc" : "") << "\n";
  in << "fix weight free gravity " << num(c.gravity) << (dim == 2 ? " vector 0 -1 0" : " vector 0 0 -1") << "\n";
  const double period = 2.0 * std::numbers::pi / floor.omega;
  if (floor.ramp_done_at_start() && floor.phase_origin == 0.0) {
    in << "fix shake floor move wiggle " << (dim == 2 ? "0 " : "0 0 ") << num(floor.amplitude)
       << (dim == 2 ? " 0 " : " ") << num(period) << "\n";
  } else {
    // SPEC §5: z_b = a(t) sin(omega (t - t_0)), a ramping linearly over [t_r, t_r + T_a].
    const double rs = floor.ramp_start, rd = floor.ramp_duration, re = rs + rd;
    std::string phase = "(time-";
    phase.append(term(floor.phase_origin)).push_back(')');
    in << "variable zero equal 0.0\n";
    if (rd > 0.0) {
      in << "variable ramp equal \"(time>=" << term(re) << ")+(time<" << term(re) << ")*(time>" << term(rs)
         << ")*(time-" << term(rs) << ")/" << term(rd) << "\"\n";
      in << "variable ramp_rate equal \"(time>" << term(rs) << ")*(time<" << term(re) << ")*" << term(c.floor.amplitude / rd)
         << "\"\n";
    } else {
      in << "variable ramp equal \"(time>=" << term(rs) << ")\"\nvariable ramp_rate equal 0.0\n";
    }
    in << "variable zb equal \"" << term(floor.amplitude) << "*v_ramp*sin(" << term(floor.omega) << "*" << phase
       << ")\"\n";
    in << "variable vb equal \"v_ramp_rate*sin(" << term(floor.omega) << "*" << phase << ")+" << term(floor.amplitude)
       << "*v_ramp*" << term(floor.omega) << "*cos(" << term(floor.omega) << "*" << phase << ")\"\n";
    if (dim == 2) in << "fix shake floor move variable v_zero v_zb NULL v_zero v_vb NULL\n";
    else in << "fix shake floor move variable v_zero v_zero v_zb v_zero v_zero v_vb\n";
  }
  if (dim == 2) in << "fix plane all enforce2d\n";
  if (options.removal && std::isfinite(c.removal_radius)) {
    // SPEC §6: grains whose centre is below the floor top beyond R leave the disk.
    const std::string radius = num(c.removal_radius);
    if (dim == 2) {
      in << "region beyond_left block INF -" << radius << " INF 0 INF INF\n";
      in << "region beyond_right block " << radius << " INF INF 0 INF INF\n";
      in << "region off_disk union 2 beyond_left beyond_right\n";
    } else {
      in << "region outside cylinder z 0 0 " << radius << " INF INF side out\n";
      in << "region below block INF INF INF INF INF 0\n";
      in << "region off_disk intersect 2 outside below\n";
    }
    in << "fix leave free evaporate 20 1000000000 off_disk 4242\n";
  }
  in << "timestep " << num(c.dt) << "\n";
  if (!options.dump_file.empty()) {
    // Frames at step 0 and at the steps nearest dump_origin + k dump_interval: on the dump
    // at step s_k (time within dt/2 of t0 + k interval) the next one is k + 1.
    const double t0 = options.dump_origin - 0.5 * c.dt, dt_dump = options.dump_interval;
    in << "variable next_k equal \"(time>=" << term(t0) << ")*(floor((time-" << term(t0) << ")/" << term(dt_dump)
       << ")+1)\"\n";
    in << "variable next_dump equal \"round((" << term(options.dump_origin) << "+v_next_k*" << term(dt_dump) << ")/"
       << term(c.dt) << ")\"\n";
    in << "dump grains free custom 1 " << options.dump_file << " id type x y z vx vy vz diameter\n";
    in << "dump_modify grains every v_next_dump first yes sort id format float %.17g\n";
  }
  in << "compute ke_free free ke\n" << options.extra_setup;
  in << "thermo_style custom " << options.thermo_columns << "\n";
  in << "thermo_modify norm no lost ignore flush yes\n";
  in << "thermo " << (options.thermo_every > 0 ? options.thermo_every : std::max<std::uint64_t>(options.steps, 1)) << "\n";
  in << "run " << options.steps << "\n";
  return in.str();
}

}  // namespace pileflow::interop
