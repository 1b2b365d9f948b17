#include "core/job/sweep.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include <google/protobuf/descriptor.h>
#include <nlohmann/json.hpp>

#include "core/job/spec.h"

namespace pileflow::job {
namespace {

using Json = nlohmann::ordered_json;

std::string value_text(const std::string& source, const std::string& key, const Json& value) {
  if (value.is_string()) return value.get<std::string>();
  if (value.is_number_integer()) return std::to_string(value.get<long long>());
  if (value.is_number()) return format_number(value.get<double>());
  if (value.is_boolean()) return value.get<bool>() ? "true" : "false";
  throw std::invalid_argument(source + ": " + key + " = " + value.dump() + ": allowed a number or a string");
}

void refuse_unknown_keys(const std::string& source, const std::string& where, const Json& object,
                         const std::vector<std::string>& allowed) {
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (const auto& name : allowed) known = known || key == name;
    if (!known) {
      std::string list;
      for (const auto& name : allowed) list += (list.empty() ? "" : ", ") + name;
      throw std::invalid_argument(source + ": unknown key \"" + key + "\" in " + where + ": allowed " + list);
    }
  }
}

int replicates_of(const std::string& source, const Json& value) {
  if (!value.is_number_integer() || value.get<long long>() < 1 || value.get<long long>() > 1000) {
    throw std::invalid_argument(source + ": replicates = " + value.dump() + ": allowed an integer from 1 to 1000");
  }
  return static_cast<int>(value.get<long long>());
}

}  // namespace

std::vector<std::string> grid_values(const std::string& key, const std::string& text) {
  std::vector<std::string> values;
  if (text.find(':') != std::string::npos) {
    std::vector<double> parts;
    std::stringstream in(text);
    std::string part;
    while (std::getline(in, part, ':')) {
      std::size_t used = 0;
      double value = 0;
      try {
        value = std::stod(part, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != part.size() || part.empty() || !std::isfinite(value)) {
        throw SpecError(key, text, "a range lo:hi:step of three numbers");
      }
      parts.push_back(value);
    }
    if (parts.size() != 3 || parts[2] <= 0 || parts[1] < parts[0]) {
      throw SpecError(key, text, "a range lo:hi:step with lo <= hi and step > 0");
    }
    const double count = std::floor((parts[1] - parts[0]) / parts[2] + 1e-9);
    if (count > 10000) throw SpecError(key, text, "a range of at most 10000 values");
    for (int i = 0; i <= static_cast<int>(count); ++i) {
      char buffer[64];
      std::snprintf(buffer, sizeof buffer, "%.12g", parts[0] + i * parts[2]);
      values.emplace_back(buffer);
    }
    return values;
  }
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) values.push_back(item);
  }
  if (values.empty()) throw SpecError(key, text, "at least one value");
  return values;
}

std::vector<proto::JobSpec> expand_sweep(const proto::JobSpec& base, const std::vector<SweepBlock>& blocks) {
  std::vector<proto::JobSpec> out;
  for (const auto& block : blocks) {
    if (block.replicates < 1) throw SpecError("replicates", std::to_string(block.replicates), "at least 1");
    std::vector<proto::JobSpec> specs = {base};
    for (const auto& [key, values] : block.axes) {
      std::vector<proto::JobSpec> expanded;
      for (const auto& spec : specs) {
        for (const auto& value : values) {
          proto::JobSpec next = spec;
          set_field(next, key, value);
          expanded.push_back(std::move(next));
        }
      }
      specs = std::move(expanded);
    }
    for (const auto& spec : specs) {
      for (int r = 0; r < block.replicates; ++r) {
        proto::JobSpec next = spec;
        next.set_seed(spec.seed() + static_cast<std::uint64_t>(r));
        out.push_back(std::move(next));
      }
    }
  }
  for (const auto& spec : out) validate(spec);  // say which value is wrong before anything is sent
  return out;
}

SweepFile parse_sweep_file(const std::string& text, const std::string& source) {
  Json file;
  try {
    file = Json::parse(text);
  } catch (const std::exception& e) {
    throw std::invalid_argument(source + " is not JSON: " + e.what());
  }
  if (!file.is_object()) throw std::invalid_argument(source + ": a sweep file is one JSON object");
  refuse_unknown_keys(source, "the sweep file", file, {"about", "preset", "set", "grids"});
  SweepFile sweep;
  if (file.contains("about")) {
    if (!file["about"].is_string()) throw std::invalid_argument(source + ": about must be a string");
    sweep.about = file["about"].get<std::string>();
  }
  if (!file.contains("preset") || !file["preset"].is_string()) {
    throw std::invalid_argument(source + ": \"preset\" (a string naming a preset) is required");
  }
  sweep.base = preset(file["preset"].get<std::string>());
  if (file.contains("set")) {
    if (!file["set"].is_object()) throw std::invalid_argument(source + ": \"set\" must be an object of field: value");
    for (const auto& [key, value] : file["set"].items()) set_field(sweep.base, key, value_text(source, key, value));
  }
  if (!file.contains("grids") || !file["grids"].is_array() || file["grids"].empty()) {
    throw std::invalid_argument(source + ": \"grids\" (a non-empty list of {\"grid\": {...}, \"replicates\": N}) is required");
  }
  for (const auto& block_json : file["grids"]) {
    if (!block_json.is_object()) throw std::invalid_argument(source + ": each entry of grids must be an object");
    refuse_unknown_keys(source, "a grids entry", block_json, {"grid", "replicates"});
    SweepBlock block;
    if (block_json.contains("replicates")) block.replicates = replicates_of(source, block_json["replicates"]);
    if (!block_json.contains("grid") || !block_json["grid"].is_object()) {
      throw std::invalid_argument(source + ": each entry of grids needs \"grid\": {field: values}");
    }
    for (const auto& [key, value] : block_json["grid"].items()) {
      std::vector<std::string> values;
      const auto* field = proto::JobSpec::descriptor()->FindFieldByName(key);
      if (field != nullptr && field->is_repeated()) {
        // A list field (analysis_r_mm) is one value of the grid, not an axis of values.
        std::string list;
        for (const auto& item : value.is_array() ? value : Json::array({value})) {
          if (!list.empty()) list += ',';
          list += value_text(source, key, item);
        }
        values.push_back(list);
      } else if (value.is_array()) {
        for (const auto& item : value) values.push_back(value_text(source, key, item));
        if (values.empty()) throw SpecError(key, "[]", "at least one value");
      } else {
        values = grid_values(key, value_text(source, key, value));
      }
      proto::JobSpec scratch = sweep.base;  // an unknown key or unreadable value is named here
      for (const auto& v : values) set_field(scratch, key, v);
      block.axes.emplace_back(key, std::move(values));
    }
    sweep.blocks.push_back(std::move(block));
  }
  return sweep;
}

}  // namespace pileflow::job
