#pragma once
// The JobSpec in one place: presets (complete specs), the one validation function, the
// `--set key=value` parser and the canonical hash that recognises identical jobs.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <google/protobuf/descriptor.h>

#include "core/dem/contact_law.h"
#include "core/util/hash.h"
#include "pileflow.pb.h"

namespace pileflow::job {

// A refused spec value. what() names the field, the value and what is allowed.
class SpecError : public std::invalid_argument {
 public:
  SpecError(std::string field, const std::string& value, const std::string& allowed);
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

std::vector<std::string> preset_names();

// A complete, valid JobSpec for a preset (small-2d, small-3d, paper-2d, paper-3d).
// Throws SpecError for an unknown name.
proto::JobSpec preset(const std::string& name);

// Sets one field from its text form, by the field's name in pileflow.proto. Repeated
// fields take a comma-separated list. Throws SpecError for an unknown key or bad text.
void set_field(proto::JobSpec& spec, const std::string& key, const std::string& value);

// An enum value as `--set` takes it: MODEL_NDT is "ndt", CONTACT_LAW_HERTZ_MINDLIN is
// "hertz_mindlin" (the enum's name in upper snake case is the prefix).
std::string enum_short_name(const google::protobuf::EnumValueDescriptor& value);

// A scalar or repeated field's value as people read it (numbers as format_number, lists
// comma-separated, enums by enum_short_name); nullopt for a message field.
std::optional<std::string> field_text(const proto::JobSpec& spec, const google::protobuf::FieldDescriptor& field);

// Parses "key=value" and calls set_field.
void apply_assignment(proto::JobSpec& spec, const std::string& assignment);

// The one validation function: throws SpecError for the first refused field.
void validate(const proto::JobSpec& spec);

// Canonical hash of everything that determines the result (execution-only fields such as
// checkpoint_every_s and the informational preset name are excluded). 16 hex digits.
// snapshot_every_s is included although it does not change the result: it changes the
// job's files, and an identical job without snapshots must not stand in for one with them.
std::string spec_hash(const proto::JobSpec& spec);

// The vibration's peak speed v_vib = A 2 pi f (mm/s) and its peak acceleration in units of
// gravity, Gamma = A (2 pi f)^2 / g (physics §5).
double v_vib_mm_s(const proto::JobSpec& spec);
double gamma(const proto::JobSpec& spec);

// The contact law's parameters of a spec (core units), for dem::derive_contact_law.
dem::ContactParameters contact_parameters(const proto::JobSpec& spec);

// Analysis radii in mm: the spec's, or 1/4, 1/2, 3/4 of the disk radius (SPEC §7).
std::vector<double> analysis_radii_mm(const proto::JobSpec& spec);

// A sector job's floor and post (core/dem/sector.h), mm; 0 for the whole disk. The floor
// begins where no grain is within reach of both faces (the list's reach: a largest
// diameter plus the skin and the floor's excursion), 0.1 d further for overlaps; the
// frictionless post on the axis covers its first half grain.
double sector_floor_inner_mm(const proto::JobSpec& spec);
double sector_post_radius_mm(const proto::JobSpec& spec);
// The wedge's angle in radians (0: the whole disk), and how many wedges make the disk.
double sector_angle(const proto::JobSpec& spec);
double sectors_in_disk(const proto::JobSpec& spec);

// A number as people read it back in messages and tables: 9 significant digits.
std::string format_number(double value);

// FNV-1a 64-bit over bytes (core/util/hash.h), used for spec and state hashes.
using util::fnv1a64;
using util::hex64;

}  // namespace pileflow::job
