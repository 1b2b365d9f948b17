#pragma once
// `pileflow table --mu pooled|repose|VALUE`: the study table (docs/analysis.md, "Tables
// across conditions"). The groups are those of fit_table (the same keys, the same order);
// each group's jobs' measurement points, as the store keeps them, are fitted together by
// analysis::study_table, with a fit error and a bootstrap over the group's jobs per value.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/analysis/measurements.h"
#include "server/store.h"

namespace pileflow::server {

struct StudyQuery {
  std::string mu;                // "pooled", "repose" or a number in (0, 2)
  double reference_slope = 0.2;  // in (0, 2)
  std::string preset;            // for messages only
};

// {"by", "mu_mode", "mu", "mu_err", "mu_err_bootstrap", "reference_slope", "note",
//  "rows": [{"key": {field: text}, "jobs", "n_jobs", "n_points", "mu", "v_vib_mm_s",
//            "c", "c_err", "c_err_bootstrap", ... for c, c0, a, v_bar_ref, mu_free,
//            "reference_slope", "c_mu_correlation", "note",
//            "per_job": {"ndt_bulk.c": {"mean", "sd", "n", "fit_error"}, ...}}]}
// Non-finite numbers are null. Throws RequestError for a bad --mu or --reference-slope,
// an empty selection, or a pooled mu over jobs of both dimensions.
nlohmann::json study_table_json(const std::vector<std::shared_ptr<const FitRow>>& rows,
                                const std::vector<std::string>& by,
                                const std::map<std::int64_t, std::vector<analysis::MeasurementRow>>& measurements,
                                const StudyQuery& query);

}  // namespace pileflow::server
