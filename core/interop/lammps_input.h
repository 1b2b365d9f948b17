#pragma once
// A pile handed to LAMMPS: a data file (atom_style sphere) and an input script that runs the
// same scene with pair_style granular (or gran/hooke/history), in core units (units lj:
// d = m = g = 1). Shared by `pileflow run --export-lammps`, `pileflow export --lammps` and
// bench/bench_dem_vs_lammps. docs/interop.md lists what differs from our own run.
#include <cstdint>
#include <string>
#include <vector>

#include "core/dem/vec3.h"
#include "core/dem/grains.h"
#include "core/dem/world.h"

namespace pileflow::interop {

struct LammpsScene {
  int dimension = 3;
  dem::WorldConfig config;  // law, dt, gravity, removal radius and floor motion (core units)
  // Script time 0 is the data file's instant; the floor ramps over [ramp_start,
  // ramp_start + ramp_duration] and oscillates about phase_origin as config.floor says,
  // shifted by time_origin (the core time of the data file's instant).
  double time_origin = 0.0;
  std::vector<dem::Vec3> position, velocity, spin;
  std::vector<double> diameter;
  std::vector<std::uint64_t> id;  // empty: 1, 2, ... in order
  std::vector<dem::GrainKind> kind;
};

// The grains of a world at its current instant (free and floor).
LammpsScene scene_of(const dem::World& world);

struct LammpsRunOptions {
  std::string style = "granular";  // or "hooke/history"
  double skin = 0.3;               // LAMMPS neighbor skin, core units
  std::uint64_t steps = 1000;
  std::uint64_t thermo_every = 0;  // 0: once, at the end
  std::string data_file = "scene.data";
  bool removal = true;             // delete free grains below the floor top beyond R (fix evaporate)
  std::string extra_setup;         // LAMMPS commands placed before the thermo settings
  std::string thermo_columns = "step atoms c_ke_free";
  // Dump of the free grains (id type x y z vx vy vz diameter): none when dump_file is empty.
  // Frames at step 0 and at the steps nearest dump_origin + k * dump_interval (core time
  // units of the script, k = 0, 1, ...), as our own profile samples.
  std::string dump_file;
  double dump_origin = 0.0;
  double dump_interval = 0.0;
};

std::string lammps_data(const LammpsScene& scene);
std::string lammps_input(const LammpsScene& scene, const LammpsRunOptions& options);

}  // namespace pileflow::interop
