#include "core/job/spec.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <sstream>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/reflection.h>

#include "core/dem/world.h"

namespace pileflow::job {
namespace {

using google::protobuf::FieldDescriptor;

double parse_double(const std::string& key, const std::string& text) {
  double v = 0;
  const char* begin = text.data();
  const char* end = begin + text.size();
  auto [ptr, ec] = std::from_chars(begin, end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) {
    throw SpecError(key, text, "a finite number");
  }
  return v;
}

std::uint64_t parse_unsigned(const std::string& key, const std::string& text) {
  std::uint64_t v = 0;
  const char* begin = text.data();
  const char* end = begin + text.size();
  auto [ptr, ec] = std::from_chars(begin, end, v);
  if (ec != std::errc() || ptr != end) throw SpecError(key, text, "a non-negative integer");
  return v;
}

void require_range(const std::string& field, double v, double lo, double hi,
                   bool lo_open = false, bool hi_open = false) {
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  if (!ok) {
    std::string allowed = std::string(lo_open ? "(" : "[") + format_number(lo) + ", " +
                          format_number(hi) + (hi_open ? ")" : "]");
    throw SpecError(field, format_number(v), allowed);
  }
}

// Levenshtein distance: how many single-letter edits turn a into b.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// MODEL_ for enum Model, CONTACT_LAW_ for enum ContactLaw.
std::string enum_prefix(const google::protobuf::EnumDescriptor& e) {
  std::string prefix;
  for (char c : e.name()) {
    if (std::isupper(static_cast<unsigned char>(c)) && !prefix.empty()) prefix += '_';
    prefix += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  }
  return prefix + '_';
}

proto::JobSpec base_spec() {
  proto::JobSpec s;
  s.set_model(proto::MODEL_DEM);
  s.set_dimension(2);
  s.set_grain_diameter_mm(0.5);  // alumina beads, SPEC §1
  s.set_grain_mass_g(2.5e-4);
  s.set_gravity_mm_s2(9800.0);
  s.set_min_diameter_ratio(1.0 / std::sqrt(2.0));  // SPEC §2
  const dem::ContactParameters contact;  // the one place for the contact defaults
  s.set_contact_law(contact.law);
  s.set_stiffness_kn(contact.normal_stiffness);
  s.set_kt_over_kn(contact.stiffness_ratio);
  s.set_youngs_modulus(contact.youngs_modulus);
  s.set_poisson_ratio(contact.poisson_ratio);
  s.set_friction_mu(contact.friction);
  s.set_restitution(contact.restitution);
  s.set_dt_fraction(20.0);
  s.set_amplitude_mm(0.04);  // reference condition, SPEC §5
  s.set_frequency_hz(200.0);
  s.set_ramp_s(0.25);
  s.set_disk_radius_mm(40.0);
  s.set_fill_fraction(0.75);
  s.set_initial_slope(0.6);
  s.set_settle_energy(1e-4);
  s.set_settle_hold_s(0.05);
  s.set_settle_max_s(5.0);
  s.set_duration_s(5.0);
  s.set_seed(1);
  s.set_sample_rate_hz(50.0);
  s.set_flux_window_s(0.1);
  s.set_column_width_mm(1.0);
  s.set_velocity_periods(20);
  s.set_slope_half_window_mm(5.0);
  s.set_ndt_c(0.0);
  s.set_ndt_mu(0.0);
  s.set_ndt_cells(400);
  s.set_ndt_initial("cone");
  s.set_ndt_initial_slope(0.45);
  s.set_checkpoint_every_s(120.0);
  return s;
}

}  // namespace

std::string enum_short_name(const google::protobuf::EnumValueDescriptor& value) {
  const std::string prefix = enum_prefix(*value.type());
  std::string name = value.name().rfind(prefix, 0) == 0 ? value.name().substr(prefix.size()) : value.name();
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

std::optional<std::string> field_text(const proto::JobSpec& spec, const FieldDescriptor& field) {
  const auto* reflection = spec.GetReflection();
  if (field.is_repeated()) {
    if (field.cpp_type() != FieldDescriptor::CPPTYPE_DOUBLE) return std::nullopt;
    std::string text;
    for (int i = 0; i < reflection->FieldSize(spec, &field); ++i) {
      text += std::string(i ? "," : "") + format_number(reflection->GetRepeatedDouble(spec, &field, i));
    }
    return text;
  }
  switch (field.cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE: return format_number(reflection->GetDouble(spec, &field));
    case FieldDescriptor::CPPTYPE_FLOAT: return format_number(reflection->GetFloat(spec, &field));
    case FieldDescriptor::CPPTYPE_UINT32: return std::to_string(reflection->GetUInt32(spec, &field));
    case FieldDescriptor::CPPTYPE_UINT64: return std::to_string(reflection->GetUInt64(spec, &field));
    case FieldDescriptor::CPPTYPE_INT32: return std::to_string(reflection->GetInt32(spec, &field));
    case FieldDescriptor::CPPTYPE_INT64: return std::to_string(reflection->GetInt64(spec, &field));
    case FieldDescriptor::CPPTYPE_BOOL: return std::string(reflection->GetBool(spec, &field) ? "true" : "false");
    case FieldDescriptor::CPPTYPE_STRING: return reflection->GetString(spec, &field);
    case FieldDescriptor::CPPTYPE_ENUM: return enum_short_name(*reflection->GetEnum(spec, &field));
    case FieldDescriptor::CPPTYPE_MESSAGE: break;
  }
  return std::nullopt;
}

double v_vib_mm_s(const proto::JobSpec& spec) {
  return spec.amplitude_mm() * 2.0 * std::numbers::pi * spec.frequency_hz();
}

double gamma(const proto::JobSpec& spec) {
  const double omega = 2.0 * std::numbers::pi * spec.frequency_hz();
  return spec.amplitude_mm() * omega * omega / spec.gravity_mm_s2();
}

std::string format_number(double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", value);
  return buf;
}

SpecError::SpecError(std::string field, const std::string& value, const std::string& allowed)
    : std::invalid_argument("invalid " + field + " = " + value + ": allowed " + allowed),
      field_(std::move(field)) {}

std::vector<std::string> preset_names() {
  return {"small-2d", "demo-2d", "small-3d", "paper-2d", "paper-3d", "paper-3d-sector"};
}

proto::JobSpec preset(const std::string& name) {
  proto::JobSpec s = base_spec();
  s.set_preset(name);
  if (name == "paper-2d") {
    return s;
  }
  // paper-3d-sector: paper-3d as a periodic 60 degree sector about the axis, a sixth of
  // the grains (docs/physics.md, "Periodic sectors"; `pileflow plan` says where a sector
  // was measured to agree with the whole pile).
  if (name == "paper-3d" || name == "paper-3d-sector") {
    s.set_dimension(3);
    s.set_fill_fraction(0.55);
    if (name == "paper-3d-sector") s.set_sector_deg(60.0);
    return s;
  }
  if (name == "small-2d") {
    s.set_disk_radius_mm(10.0);
    s.set_duration_s(1.0);
    s.set_slope_half_window_mm(2.0);
    return s;
  }
  // Half the paper's disk for 1.5 s: the smallest 2D pile whose profiles stay thicker
  // than 5 d long enough for the velocity-profile fits (c0, a) at the analysis radii;
  // about 10 s on 2 threads.
  if (name == "demo-2d") {
    s.set_disk_radius_mm(20.0);
    s.set_duration_s(1.5);
    s.set_slope_half_window_mm(2.5);
    return s;
  }
  if (name == "small-3d") {
    s.set_dimension(3);
    s.set_fill_fraction(0.55);
    s.set_disk_radius_mm(5.0);
    s.set_duration_s(0.5);
    s.set_slope_half_window_mm(1.5);
    return s;
  }
  std::string allowed;
  for (const auto& n : preset_names()) allowed += (allowed.empty() ? "" : ", ") + n;
  throw SpecError("preset", name, "one of " + allowed);
}

void set_field(proto::JobSpec& spec, const std::string& key, const std::string& value) {
  const auto* descriptor = spec.GetDescriptor();
  const FieldDescriptor* field = descriptor->FindFieldByName(key);
  if (field == nullptr) {
    std::string allowed, nearest;
    std::size_t best = std::string::npos;
    for (int i = 0; i < descriptor->field_count(); ++i) {
      const std::string& name = descriptor->field(i)->name();
      allowed += (i ? ", " : "") + name;
      const std::size_t distance = edit_distance(key, name);
      if (distance < best) best = distance, nearest = name;
    }
    // A key a few letters off (restitusion) is probably a typo of the nearest field.
    const std::string hint = best <= std::max<std::size_t>(2, key.size() / 4) ? " (did you mean " + nearest + "?)" : "";
    throw SpecError("key", key + hint, "one of " + allowed);
  }
  const auto* reflection = spec.GetReflection();
  if (field->is_repeated()) {
    if (field->cpp_type() != FieldDescriptor::CPPTYPE_DOUBLE) {
      throw SpecError(key, value, "a comma-separated list of numbers");
    }
    reflection->ClearField(&spec, field);
    std::stringstream in(value);
    std::string item;
    while (std::getline(in, item, ',')) {
      if (!item.empty()) reflection->AddDouble(&spec, field, parse_double(key, item));
    }
    return;
  }
  switch (field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      reflection->SetDouble(&spec, field, parse_double(key, value));
      return;
    case FieldDescriptor::CPPTYPE_UINT32: {
      const auto v = parse_unsigned(key, value);
      if (v > 0xffffffffULL) throw SpecError(key, value, "an integer below 2^32");
      reflection->SetUInt32(&spec, field, static_cast<std::uint32_t>(v));
      return;
    }
    case FieldDescriptor::CPPTYPE_UINT64:
      reflection->SetUInt64(&spec, field, parse_unsigned(key, value));
      return;
    case FieldDescriptor::CPPTYPE_STRING:
      reflection->SetString(&spec, field, value);
      return;
    case FieldDescriptor::CPPTYPE_ENUM: {
      // Values by their short lower-case name: model=ndt for MODEL_NDT,
      // contact_law=hertz_mindlin for CONTACT_LAW_HERTZ_MINDLIN (the prefix is the
      // enum's name in upper snake case), or by their full name.
      const auto* e = field->enum_type();
      const std::string prefix = enum_prefix(*e);
      std::string upper = prefix;
      for (char c : value) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      const auto* ev = e->FindValueByName(upper);
      if (ev == nullptr) ev = e->FindValueByName(value);
      if (ev == nullptr) {
        std::string allowed;
        for (int i = 0; i < e->value_count(); ++i) {
          allowed += (i ? (i + 1 == e->value_count() ? " or " : ", ") : "") + enum_short_name(*e->value(i));
        }
        throw SpecError(key, value, allowed);
      }
      reflection->SetEnum(&spec, field, ev);
      return;
    }
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64:
    case FieldDescriptor::CPPTYPE_FLOAT:
    case FieldDescriptor::CPPTYPE_BOOL:
    case FieldDescriptor::CPPTYPE_MESSAGE:
      break;
  }
  throw SpecError(key, value, "a field type that --set supports");
}

void apply_assignment(proto::JobSpec& spec, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw SpecError("--set", assignment, "key=value");
  }
  set_field(spec, assignment.substr(0, eq), assignment.substr(eq + 1));
}

void validate(const proto::JobSpec& s) {
  if (s.dimension() != 2 && s.dimension() != 3) {
    throw SpecError("dimension", std::to_string(s.dimension()), "2 or 3");
  }
  require_range("grain_diameter_mm", s.grain_diameter_mm(), 0.0, 100.0, true);
  require_range("grain_mass_g", s.grain_mass_g(), 0.0, 1e6, true);
  require_range("gravity_mm_s2", s.gravity_mm_s2(), 0.0, 1e8, true);
  require_range("min_diameter_ratio", s.min_diameter_ratio(), 0.5, 1.0);
  if (const auto error = dem::validate_contact(contact_parameters(s), false)) {
    throw SpecError(error->field, error->value, error->allowed);
  }
  // SPEC §3: a step coarser than t_col/10 is refused.
  require_range("dt_fraction", s.dt_fraction(), 10.0, 1e5);
  const double d = s.grain_diameter_mm();
  require_range("amplitude_mm", s.amplitude_mm(), 0.0, 20.0 * d);
  require_range("frequency_hz", s.frequency_hz(), 0.0, 1e5);
  // A vibrated floor needs a frequency: at f = 0 with A > 0 the floor never moves, yet the fits
  // scale by v_vib = A 2 pi f = 0 (SPEC §5) and divide by it.
  if (s.amplitude_mm() > 0.0 && !(s.frequency_hz() > 0.0)) {
    throw SpecError("frequency_hz", format_number(s.frequency_hz()),
                    "(0, 1e+05] when amplitude_mm > 0 (amplitude_mm = " + format_number(s.amplitude_mm()) + ")");
  }
  require_range("ramp_s", s.ramp_s(), 0.0, 100.0);
  require_range("disk_radius_mm", s.disk_radius_mm(), 5.0 * d, 2000.0 * d);
  if (s.dimension() == 2) {
    require_range("fill_fraction", s.fill_fraction(), 0.05, 0.82);
  } else {
    require_range("fill_fraction", s.fill_fraction(), 0.05, 0.62);
  }
  require_range("initial_slope", s.initial_slope(), 0.05, 3.0);
  require_range("settle_energy", s.settle_energy(), 0.0, 1.0, true);
  require_range("settle_hold_s", s.settle_hold_s(), 0.0, 100.0);
  require_range("settle_max_s", s.settle_max_s(), 0.0, 1000.0, true);
  require_range("duration_s", s.duration_s(), 0.0, 1e4);
  if (s.sector_deg() != 0.0) {
    static constexpr double kSectors[] = {30, 36, 40, 45, 60, 72, 90, 120, 180};
    const std::string allowed = "0 (the whole disk) or, for a 3D DEM job, one of 30, 36, 40, 45, 60, 72, 90, 120, 180";
    if (s.dimension() != 3 || s.model() == proto::MODEL_NDT ||
        std::find(std::begin(kSectors), std::end(kSectors), s.sector_deg()) == std::end(kSectors)) {
      throw SpecError("sector_deg", format_number(s.sector_deg()), allowed);
    }
    // The post on the axis takes a few grain diameters (sector_post_radius_mm).
    const double post = sector_post_radius_mm(s);
    if (s.disk_radius_mm() < 4.0 * post) {
      throw SpecError("disk_radius_mm", format_number(s.disk_radius_mm()),
                      "at least " + format_number(4.0 * post) + " mm (4 times the post on the axis) with sector_deg = " +
                          format_number(s.sector_deg()));
    }
  }
  require_range("sample_rate_hz", s.sample_rate_hz(), 0.0, 1e4, true);
  require_range("flux_window_s", s.flux_window_s(), 0.0, 1e3, true);
  for (double r : s.analysis_r_mm()) {
    require_range("analysis_r_mm", r, 0.0, s.disk_radius_mm(), true, true);
  }
  require_range("column_width_mm", s.column_width_mm(), 0.0, s.disk_radius_mm(), true);
  require_range("velocity_periods", s.velocity_periods(), 1.0, 1e6);
  require_range("slope_half_window_mm", s.slope_half_window_mm(), 0.0, s.disk_radius_mm(), true);
  require_range("checkpoint_every_s", s.checkpoint_every_s(), 0.0, 1e7, true);
  if (s.snapshot_every_s() != 0.0) {
    if (s.model() == proto::MODEL_NDT) {
      throw SpecError("snapshot_every_s", format_number(s.snapshot_every_s()),
                      "0 for model ndt (snapshots are of grains, a DEM job's)");
    }
    const double every = s.snapshot_every_s();
    const std::string allowed = "0 (none) or a time in [0.0001, 10000] s giving at most 100000 frames over duration_s";
    if (!std::isfinite(every) || every < 1e-4 || every > 1e4 || s.duration_s() / every > 1e5) {
      throw SpecError("snapshot_every_s", format_number(every), allowed);
    }
  }
  if (s.model() == proto::MODEL_NDT) {
    require_range("ndt_c", s.ndt_c(), 0.0, 1e3, true);
    require_range("ndt_mu", s.ndt_mu(), 0.0, 10.0, true);
    require_range("ndt_cells", s.ndt_cells(), 8.0, 1e6);
    if (s.ndt_initial() != "cone" && s.ndt_initial().rfind("job:", 0) != 0) {
      throw SpecError("ndt_initial", s.ndt_initial(), "cone or job:<id>");
    }
    require_range("ndt_initial_slope", s.ndt_initial_slope(), 0.0, 10.0, true);
  }
}

std::string spec_hash(const proto::JobSpec& spec) {
  proto::JobSpec canonical = spec;
  canonical.clear_preset();
  canonical.clear_checkpoint_every_s();
  // Parameters the chosen contact law does not read do not change the result.
  const auto& used = dem::law_info(spec.contact_law()).parameters;
  const auto* descriptor = canonical.GetDescriptor();
  for (const dem::LawInfo& law : dem::all_laws()) {
    for (const dem::ContactParameter* parameter : law.parameters) {
      if (std::find(used.begin(), used.end(), parameter) != used.end()) continue;
      canonical.GetReflection()->ClearField(&canonical, descriptor->FindFieldByName(parameter->spec_field));
    }
  }
  std::string bytes;
  {
    google::protobuf::io::StringOutputStream raw(&bytes);
    google::protobuf::io::CodedOutputStream coded(&raw);
    coded.SetSerializationDeterministic(true);
    canonical.SerializeToCodedStream(&coded);
  }
  return hex64(fnv1a64(bytes.data(), bytes.size()));
}

dem::ContactParameters contact_parameters(const proto::JobSpec& spec) {
  dem::ContactParameters p;
  p.law = spec.contact_law();
  p.normal_stiffness = spec.stiffness_kn();
  p.stiffness_ratio = spec.kt_over_kn();
  p.youngs_modulus = spec.youngs_modulus();
  p.poisson_ratio = spec.poisson_ratio();
  p.friction = spec.friction_mu();
  p.restitution = spec.restitution();
  return p;
}

double sector_angle(const proto::JobSpec& spec) { return spec.sector_deg() * std::numbers::pi / 180.0; }

double sectors_in_disk(const proto::JobSpec& spec) {
  return spec.sector_deg() == 0.0 ? 1.0 : 360.0 / spec.sector_deg();
}

double sector_floor_inner_mm(const proto::JobSpec& spec) {
  if (spec.sector_deg() == 0.0) return 0.0;
  const double d = spec.grain_diameter_mm();
  const double reach = 1.0 + dem::WorldConfig::default_skin(3) + 2.0 * spec.amplitude_mm() / d;  // core units
  constexpr double kOverlapMargin = 0.1;
  return d * (dem::minimum_centre_radius(sector_angle(spec), reach) + kOverlapMargin);
}

double sector_post_radius_mm(const proto::JobSpec& spec) {
  if (spec.sector_deg() == 0.0) return 0.0;
  // The floor runs half a grain under the post, so that no gap opens between the two.
  constexpr double kFloorUnderPost = 0.5;
  return sector_floor_inner_mm(spec) + kFloorUnderPost * spec.grain_diameter_mm();
}

std::vector<double> analysis_radii_mm(const proto::JobSpec& spec) {
  if (spec.analysis_r_mm_size() > 0) {
    return {spec.analysis_r_mm().begin(), spec.analysis_r_mm().end()};
  }
  const double R = spec.disk_radius_mm();
  return {0.25 * R, 0.5 * R, 0.75 * R};  // 10, 20, 30 mm at R = 40 mm (SPEC §7)
}

}  // namespace pileflow::job
