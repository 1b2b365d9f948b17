#pragma once
// The continuum problem of an NDT JobSpec (model = ndt; SPEC §10).
#include "core/ndt/problem.h"
#include "pileflow.pb.h"

namespace pileflow::ndt {

// v_vib = A 2 pi f (SPEC §5); geometry planar for dimension 2, axisymmetric for 3; output
// bins of one grain diameter (SPEC §7.1). ndt_initial "cone" gives a cone of slope
// ndt_initial_slope whose base is the disk; "job:<id>" takes settled_profile, the stored
// profile of that job, which the caller looks up (the core does no I/O). Throws
// std::invalid_argument when a "job:" spec comes without a profile. The spec is assumed
// validated (job::validate).
Problem problem_from_spec(const proto::JobSpec& spec,
                          const SampledProfile* settled_profile = nullptr);

}  // namespace pileflow::ndt
