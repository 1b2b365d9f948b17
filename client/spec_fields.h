#pragma once
// JobSpec fields as a person reads them: each field's unit and meaning (`pileflow presets`,
// the --set help), the fields in which a job differs from its preset (`ls`, `show`) and
// `ls --where key=value`.
#include <string>
#include <utility>
#include <vector>

#include "pileflow.pb.h"

namespace pileflow::client {

struct SpecFieldInfo {
  std::string name, unit, meaning;
};

// Every settable JobSpec field in proto order (the informational `preset` left out).
const std::vector<SpecFieldInfo>& spec_field_infos();

// The field's value as text (numbers to 9 significant digits, lists comma-separated).
std::string spec_value_text(const proto::JobSpec& spec, const std::string& field);

// (field, value) for every field where the spec differs from the preset it names (from
// the defaults of paper-2d where it names none), checkpoint_every_s left out.
std::vector<std::pair<std::string, std::string>> spec_differences(const proto::JobSpec& spec);
// "restitution=0.9 seed=2", or "(as preset)".
std::string differences_text(const proto::JobSpec& spec);

// Does the spec's field have this value ("0.9" matches 0.90)? Throws job::SpecError for an
// unknown field, with the field probably meant.
bool spec_matches(const proto::JobSpec& spec, const std::string& field, const std::string& value);

// "Keys (units): amplitude_mm (mm), ..." for --set's help.
std::string set_keys_help();

}  // namespace pileflow::client
