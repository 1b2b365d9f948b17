#include "server/initial_profile.h"

#include <stdexcept>

#include "core/ndt/profile_transfer.h"

namespace pileflow::server {

std::optional<std::string> initial_profile_csv_for(Store& store, const proto::JobSpec& spec) {
  if (spec.model() != proto::MODEL_NDT || spec.ndt_initial().rfind("job:", 0) != 0) return std::nullopt;
  const std::string name = spec.ndt_initial();
  const std::int64_t source_id = std::strtoll(name.c_str() + 4, nullptr, 10);
  const auto source = store.job(source_id, false);
  if (!source || source->state() != "succeeded") {
    throw std::runtime_error("ndt_initial = " + name + ": job " + std::to_string(source_id) +
                             (source ? " is " + source->state() : std::string(" does not exist")) +
                             "; the initial profile comes from a succeeded DEM job");
  }
  const auto files = store.files(source_id);
  // The settled profile (before vibration) in the laboratory file format of the core.
  const auto csv = files.find("settled_profile.csv");
  if (csv == files.end()) {
    throw std::runtime_error("ndt_initial = " + name + ": job " + std::to_string(source_id) +
                             " stored no settled_profile.csv (is it a DEM job?)");
  }
  return csv->second;
}

std::optional<ndt::SampledProfile> initial_profile_for(Store& store, const proto::JobSpec& spec) {
  const auto csv = initial_profile_csv_for(store, spec);
  if (!csv) return std::nullopt;
  return ndt::settled_profile_from_csv(*csv, spec.ndt_initial());
}

}  // namespace pileflow::server
