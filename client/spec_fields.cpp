#include "client/spec_fields.h"

#include <cstdlib>
#include <map>

#include <google/protobuf/descriptor.h>

#include "core/job/spec.h"

namespace pileflow::client {

using google::protobuf::FieldDescriptor;

const std::vector<SpecFieldInfo>& spec_field_infos() {
  static const std::vector<SpecFieldInfo> fields = {
      {"model", "", "dem (grains) or ndt (the continuum model)"},
      {"dimension", "", "2 (a slice of disks) or 3 (spheres)"},
      {"grain_diameter_mm", "mm", "largest grain diameter d"},
      {"grain_mass_g", "g", "mass m of a largest grain"},
      {"gravity_mm_s2", "mm/s^2", "gravitational acceleration g"},
      {"min_diameter_ratio", "", "diameters uniform in [ratio d, d]"},
      {"contact_law", "", "linear (spring-dashpot, the default) or hertz_mindlin"},
      {"stiffness_kn", "m g/d", "linear law: normal contact stiffness k_n"},
      {"kt_over_kn", "", "linear law: tangential over normal stiffness"},
      {"youngs_modulus", "m g/d^2", "hertz_mindlin: Young's modulus E"},
      {"poisson_ratio", "", "hertz_mindlin: Poisson ratio nu"},
      {"friction_mu", "", "microscopic (contact) friction coefficient mu_m"},
      {"restitution", "", "normal coefficient of restitution e"},
      {"dt_fraction", "", "time step dt = t_col / dt_fraction (at least 10)"},
      {"amplitude_mm", "mm", "vibration amplitude A"},
      {"frequency_hz", "Hz", "vibration frequency f"},
      {"ramp_s", "s", "time over which the vibration ramps up"},
      {"disk_radius_mm", "mm", "disk radius R"},
      {"fill_fraction", "", "packing fraction of the initial fill"},
      {"initial_slope", "", "flank slope of the filled heap"},
      {"settle_energy", "m g d", "kinetic energy per grain below which the pile is at rest"},
      {"settle_hold_s", "s", "how long it must stay below that"},
      {"settle_max_s", "s", "give up settling after this long"},
      {"duration_s", "s", "vibrated time after the ramp"},
      {"seed", "", "random seed of the fill (replicates differ in it)"},
      {"sector_deg", "deg", "3D: simulate a periodic wedge of this angle (30-180, divides 360); 0: the whole disk"},
      {"sample_rate_hz", "Hz", "profile sampling rate"},
      {"flux_window_s", "s", "flux time window dt_s"},
      {"analysis_r_mm", "mm", "analysis radii, comma-separated (empty: R/4, R/2, 3R/4)"},
      {"column_width_mm", "mm", "velocity-profile column width"},
      {"velocity_periods", "periods", "velocity displacement window in vibration periods"},
      {"slope_half_window_mm", "mm", "slope least-squares window r ± this"},
      {"ndt_c", "", "model=ndt: NDT coefficient c"},
      {"ndt_mu", "", "model=ndt: friction coefficient mu"},
      {"ndt_cells", "", "model=ndt: radial cells"},
      {"ndt_initial", "", "model=ndt: initial pile, cone or job:ID"},
      {"ndt_initial_slope", "", "model=ndt: slope of the initial cone"},
      {"checkpoint_every_s", "s (wall)", "wall seconds between checkpoints (does not change the result)"},
  };
  return fields;
}

std::string spec_value_text(const proto::JobSpec& spec, const std::string& name) {
  const FieldDescriptor* field = spec.GetDescriptor()->FindFieldByName(name);
  if (field == nullptr) throw job::SpecError("key", name, "a JobSpec field (pileflow presets NAME lists them)");
  return job::field_text(spec, *field).value_or("?");
}

std::vector<std::pair<std::string, std::string>> spec_differences(const proto::JobSpec& spec) {
  proto::JobSpec reference;
  try {
    reference = job::preset(spec.preset().empty() ? "paper-2d" : spec.preset());
  } catch (const job::SpecError&) {
    reference = job::preset("paper-2d");
  }
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& info : spec_field_infos()) {
    if (info.name == "checkpoint_every_s") continue;
    const std::string value = spec_value_text(spec, info.name);
    if (value != spec_value_text(reference, info.name)) out.emplace_back(info.name, value);
  }
  return out;
}

std::string differences_text(const proto::JobSpec& spec) {
  std::string text;
  for (const auto& [field, value] : spec_differences(spec)) text += (text.empty() ? "" : " ") + field + "=" + value;
  return text.empty() ? "(as preset)" : text;
}

bool spec_matches(const proto::JobSpec& spec, const std::string& field, const std::string& value) {
  if (spec.GetDescriptor()->FindFieldByName(field) == nullptr) {
    proto::JobSpec probe;
    job::set_field(probe, field, value);  // throws the SpecError naming the key probably meant
  }
  const std::string have = spec_value_text(spec, field);
  if (have == value) return true;
  char* end_a = nullptr;
  char* end_b = nullptr;
  const double a = std::strtod(have.c_str(), &end_a), b = std::strtod(value.c_str(), &end_b);
  return !have.empty() && !value.empty() && *end_a == '\0' && *end_b == '\0' && a == b;
}

std::string set_keys_help() {
  std::string text = "keys (unit):";
  for (const auto& info : spec_field_infos()) {
    text += " " + info.name + (info.unit.empty() ? "" : " (" + info.unit + ")") + ",";
  }
  text.pop_back();
  return text + "; `pileflow presets NAME` shows every value";
}

}  // namespace pileflow::client
