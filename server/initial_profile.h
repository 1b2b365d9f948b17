#pragma once
// A continuum job with ndt_initial = "job:<id>" starts from that job's stored settled
// profile; the core does no I/O, so the server looks it up.
#include <optional>
#include <string>

#include "core/ndt/problem.h"
#include "pileflow.pb.h"
#include "server/store.h"

namespace pileflow::server {

// nullopt when the spec does not name a job; throws std::runtime_error naming the job
// when it has no stored profile.
std::optional<ndt::SampledProfile> initial_profile_for(Store& store, const proto::JobSpec& spec);

// The two halves of it, for a remote worker: the daemon looks up the stored
// settled_profile.csv (same errors), the worker reads it.
std::optional<std::string> initial_profile_csv_for(Store& store, const proto::JobSpec& spec);
ndt::SampledProfile settled_profile_from_csv(const std::string& csv, const std::string& ndt_initial);

}  // namespace pileflow::server
