#include "core/ndt/from_spec.h"

#include <numbers>
#include <stdexcept>

namespace pileflow::ndt {

Problem problem_from_spec(const proto::JobSpec& spec, const SampledProfile* settled_profile) {
  Problem p;
  p.geometry = spec.dimension() == 3 ? analysis::Geometry::axisymmetric : analysis::Geometry::planar;
  p.law.c = spec.ndt_c();
  p.law.mu = spec.ndt_mu();
  p.law.v_vib_mm_s = spec.amplitude_mm() * 2.0 * std::numbers::pi * spec.frequency_hz();  // SPEC §5
  p.disk_radius_mm = spec.disk_radius_mm();
  p.cells = spec.ndt_cells();
  p.duration_s = spec.duration_s();
  p.sample_rate_hz = spec.sample_rate_hz();
  p.output_bin_mm = spec.grain_diameter_mm();
  if (spec.ndt_initial() == "cone") {
    p.initial = Cone{spec.ndt_initial_slope(), spec.disk_radius_mm()};
  } else if (settled_profile != nullptr) {
    p.initial = *settled_profile;
  } else {
    throw std::invalid_argument("ndt_initial = " + spec.ndt_initial() +
                                ": the stored profile of that job is needed");
  }
  return p;
}

}  // namespace pileflow::ndt
