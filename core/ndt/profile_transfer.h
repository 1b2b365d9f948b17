#pragma once
// Moving heights between the solver's cells and other grids: the initial profile onto the
// cells, and the cells onto the DEM-like output bins (SPEC §7.1), so the same analysis
// applies to both models.
#include <string>
#include <vector>

#include "core/analysis/frame.h"
#include "core/ndt/mesh.h"
#include "core/ndt/problem.h"

namespace pileflow::ndt {

// Exact cell averages of the cone (planar: over dr; axisymmetric: weighted by r), so the
// discrete volume equals the cone's.
std::vector<double> cell_averages(const Mesh& mesh, const Cone& cone);

// Linear interpolation of the samples at the cell centres.
std::vector<double> cell_values(const Mesh& mesh, const SampledProfile& profile);

std::vector<double> initial_heights(const Mesh& mesh, const InitialProfile& initial);

// The output grid: bins of width bin_mm centred at (i + 1/2) bin_mm out to the disk radius.
analysis::ProfileGrid output_grid(const Mesh& mesh, double bin_mm);

// Averages of the piecewise-constant cell heights over each bin of grid (the part of the
// bin inside the disk), weighted like the cell measures, so that a bin fully covered by
// whole cells keeps their volume.
std::vector<double> bin_averages(const Mesh& mesh, const std::vector<double>& h,
                                 const analysis::ProfileGrid& grid);

// The first profile of a laboratory-format CSV (a DEM job's settled_profile.csv), the
// initial pile of a continuum job with ndt_initial = "job:<id>" (named in messages).
// Throws std::runtime_error (or analysis::LabFormatError) when it holds no profile.
SampledProfile settled_profile_from_csv(const std::string& csv, const std::string& ndt_initial);

}  // namespace pileflow::ndt
