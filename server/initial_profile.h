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

// The stored settled_profile.csv alone (same errors), for a remote worker, which reads it
// with ndt::settled_profile_from_csv.
std::optional<std::string> initial_profile_csv_for(Store& store, const proto::JobSpec& spec);

}  // namespace pileflow::server
