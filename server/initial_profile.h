#pragma once
// A continuum job with ndt_initial = "job:<id>" starts from that job's stored settled
// profile; the core does no I/O, so the server looks it up.
#include <optional>

#include "core/ndt/problem.h"
#include "pileflow.pb.h"
#include "server/store.h"

namespace pileflow::server {

// nullopt when the spec does not name a job; throws std::runtime_error naming the job
// when it has no stored profile.
std::optional<ndt::SampledProfile> initial_profile_for(Store& store, const proto::JobSpec& spec);

}  // namespace pileflow::server
