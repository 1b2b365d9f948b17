#include "server/table.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <map>

#include <google/protobuf/descriptor.h>

#include "core/job/spec.h"
#include "server/request_error.h"
#include "core/util/json_number.h"

namespace pileflow::server {
namespace {

using google::protobuf::FieldDescriptor;


// Mean, sample standard deviation (null below two) and count.
nlohmann::json spread(const std::vector<double>& samples) {
  const double n = static_cast<double>(samples.size());
  double sum = 0;
  for (double x : samples) sum += x;
  const double mean = sum / n;
  double squares = 0;
  for (double x : samples) squares += (x - mean) * (x - mean);
  nlohmann::json out = {{"mean", samples.empty() ? nlohmann::json(nullptr) : nlohmann::json(mean)},
                        {"n", samples.size()}};
  out["sd"] = samples.size() > 1 ? nlohmann::json(std::sqrt(squares / (n - 1))) : nlohmann::json(nullptr);
  return out;
}

struct Accumulator {
  std::vector<double> samples;
  std::vector<double> with_poor;   // samples and the left-out values
  std::vector<double> std_errors;  // of the averaged fits, where finite
  double r_squared_min = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::int64_t> averaged;
  nlohmann::json left_out = nlohmann::json::array();  // [{"job", "value", "r_squared"}]

  nlohmann::json summary(const std::vector<std::int64_t>& group_jobs) const {
    nlohmann::json out = spread(samples);
    out["with_poor_fits"] = spread(with_poor);
    double error_sum = 0;
    for (double e : std_errors) error_sum += e;
    out["fit_error"] = std_errors.empty() ? nlohmann::json(nullptr)
                                          : nlohmann::json(error_sum / static_cast<double>(std_errors.size()));
    out["r_squared_min"] = util::number_or_null(r_squared_min);
    out["left_out"] = left_out;
    // Jobs of the group with no value here: their fit gave none (failed).
    std::vector<std::int64_t> present = averaged;
    for (const auto& entry : left_out) present.push_back(entry["job"].get<std::int64_t>());
    std::sort(present.begin(), present.end());
    nlohmann::json failed = nlohmann::json::array();
    for (auto job : group_jobs) {
      if (!std::binary_search(present.begin(), present.end(), job)) failed.push_back(job);
    }
    out["failed"] = failed;
    return out;
  }
};

}  // namespace

std::string spec_field_text(const proto::JobSpec& spec, const std::string& name) {
  // Conditions derived from the vibration (SPEC §5), as the study tabulates them.
  if (name == "v_vib_mm_s") return job::format_number(job::v_vib_mm_s(spec));
  if (name == "gamma") return job::format_number(job::gamma(spec));
  const auto* descriptor = spec.GetDescriptor();
  const FieldDescriptor* field = descriptor->FindFieldByName(name);
  if (field == nullptr) {
    std::string allowed = "v_vib_mm_s, gamma";
    for (int i = 0; i < descriptor->field_count(); ++i) allowed += ", " + descriptor->field(i)->name();
    throw RequestError(proto::BAD_REQUEST, "table --by " + name + ": not a spec field; allowed: " + allowed);
  }
  if (auto text = job::field_text(spec, *field)) return *text;
  throw RequestError(proto::BAD_REQUEST, "table --by " + name + ": a field of a kind that cannot group rows");
}

nlohmann::json fit_table(const std::vector<std::shared_ptr<const FitRow>>& rows, const std::vector<std::string>& by) {
  struct Group {
    std::vector<std::string> key;
    std::vector<std::int64_t> jobs;
    std::map<std::string, Accumulator> values;
  };
  // Groups sort by the numeric value of their key where it is a number.
  auto less = [](const std::vector<std::string>& a, const std::vector<std::string>& b) {
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (a[i] == b[i]) continue;
      char* end_a = nullptr;
      char* end_b = nullptr;
      const double x = std::strtod(a[i].c_str(), &end_a);
      const double y = std::strtod(b[i].c_str(), &end_b);
      if (*end_a == '\0' && *end_b == '\0' && !a[i].empty() && !b[i].empty()) return x < y;
      return a[i] < b[i];
    }
    return false;
  };
  std::map<std::vector<std::string>, Group, decltype(less)> groups(less);
  for (const auto& name : by) spec_field_text(proto::JobSpec(), name);  // refuse unknown fields even with no rows
  for (const auto& pointer : rows) {
    const FitRow& row = *pointer;
    std::vector<std::string> key;
    for (const auto& name : by) key.push_back(spec_field_text(row.spec, name));
    Group& group = groups[key];
    group.key = key;
    group.jobs.push_back(row.job_id);
    for (const auto& [name, value] : row.values) {
      if (!std::isfinite(value)) continue;
      Accumulator& accumulator = group.values[name];
      FitRow::Quality quality;
      if (auto q = row.quality.find(name); q != row.quality.end()) quality = q->second;
      accumulator.with_poor.push_back(value);
      // A fit with R² < 0 explains less than a constant would: left out of the mean (it
      // is in with_poor_fits).
      if (std::isfinite(quality.r_squared) && quality.r_squared < 0) {
        accumulator.left_out.push_back({{"job", row.job_id}, {"value", value}, {"r_squared", quality.r_squared}});
        continue;
      }
      accumulator.samples.push_back(value);
      accumulator.averaged.push_back(row.job_id);
      if (std::isfinite(quality.std_error)) accumulator.std_errors.push_back(quality.std_error);
      if (std::isfinite(quality.r_squared) &&
          !(quality.r_squared >= accumulator.r_squared_min)) {  // also replaces the NaN start
        accumulator.r_squared_min = quality.r_squared;
      }
    }
  }
  nlohmann::json out = {{"by", by}, {"rows", nlohmann::json::array()}};
  for (const auto& [key, group] : groups) {
    nlohmann::json row = {{"count", group.jobs.size()}, {"jobs", group.jobs}};
    row["key"] = nlohmann::json::object();
    for (std::size_t i = 0; i < by.size(); ++i) row["key"][by[i]] = key[i];
    row["values"] = nlohmann::json::object();
    for (const auto& [name, accumulator] : group.values) row["values"][name] = accumulator.summary(group.jobs);
    out["rows"].push_back(std::move(row));
  }
  return out;
}

}  // namespace pileflow::server
