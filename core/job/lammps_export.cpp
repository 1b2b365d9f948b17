#include "core/job/lammps_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/interop/lammps_input.h"
#include "core/job/spec.h"
#include "core/units/units.h"

namespace pileflow::job {
namespace {

std::string exact(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

units::LabScale scale_of(const proto::JobSpec& spec) {
  return {spec.grain_diameter_mm(), spec.grain_mass_g(), spec.gravity_mm_s2()};
}

std::uint64_t ramp_steps(const dem::World& world) {
  return static_cast<std::uint64_t>(std::llround(world.config().floor.ramp_duration / world.config().dt));
}

}  // namespace

std::string lammps_export_refusal(const proto::JobSpec& spec) {
  if (spec.model() != proto::MODEL_DEM) return "LAMMPS export needs model = dem";
  if (spec.contact_law() != proto::CONTACT_LAW_LINEAR) {
    return "LAMMPS export needs contact_law = linear (LAMMPS has no counterpart of the other laws' damping), not " +
           enum_short_name(*proto::ContactLaw_descriptor()->FindValueByNumber(spec.contact_law()));
  }
  if (spec.sector_deg() != 0.0) {
    return "LAMMPS export needs sector_deg = 0 (LAMMPS has no periodic sector), not " + format_number(spec.sector_deg());
  }
  return "";
}

std::string lammps_analyze_command(const proto::JobSpec& spec, const dem::World& settled) {
  const units::LabScale scale = scale_of(spec);
  const double time_unit_s = scale.time_to_lab(1.0);
  return "pileflow analyze " + std::string(kLammpsDump) + " --format lammps-dump --dimension " +
         std::to_string(spec.dimension()) + " --up " + (spec.dimension() == 2 ? "y" : "z") + " --length-mm " +
         format_number(spec.grain_diameter_mm()) + " --time-s " + exact(time_unit_s) + " --timestep " +
         exact(settled.config().dt) + " --start-step " + std::to_string(ramp_steps(settled)) +
         " --disk-radius-mm " + format_number(spec.disk_radius_mm()) + " --amplitude-mm " +
         format_number(spec.amplitude_mm()) + " --frequency-hz " + format_number(spec.frequency_hz()) +
         " --grain-diameter-mm " + format_number(spec.grain_diameter_mm());
}

std::map<std::string, std::string> lammps_export(const proto::JobSpec& spec, const dem::World& settled) {
  const units::LabScale scale = scale_of(spec);
  const interop::LammpsScene scene = interop::scene_of(settled);
  interop::LammpsRunOptions options;
  options.data_file = kLammpsData;
  const double ramp = settled.config().floor.ramp_duration;
  const double run = ramp + scale.time_to_core(spec.duration_s());
  options.steps = static_cast<std::uint64_t>(std::llround(run / settled.config().dt));
  options.thermo_every = std::max<std::uint64_t>(1, options.steps / 20);
  options.dump_file = kLammpsDump;
  options.dump_origin = ramp;
  options.dump_interval = scale.time_to_core(1.0 / spec.sample_rate_hz());
  std::string input = "# " + std::string(spec.preset().empty() ? "pileflow job" : spec.preset()) +
                      " (spec " + spec_hash(spec) + "), settled pile of " +
                      std::to_string(settled.free_grain_count()) + " grains; run the ramp (" +
                      format_number(spec.ramp_s()) + " s) and " + format_number(spec.duration_s()) +
                      " s of vibration.\n# Run: lmp -in " + kLammpsInput + "\n# Analyse: " +
                      lammps_analyze_command(spec, settled) + "\n";
  input += interop::lammps_input(scene, options);
  return {{kLammpsData, interop::lammps_data(scene)}, {kLammpsInput, input}};
}

}  // namespace pileflow::job
