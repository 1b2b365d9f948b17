#pragma once
// `pileflow table`: fitted parameters of succeeded jobs grouped by chosen spec fields,
// with mean, sample standard deviation and count over each group (the replicates).
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/store.h"

namespace pileflow::server {

// Text of one JobSpec field by its name in pileflow.proto, or of a derived condition
// (v_vib_mm_s = A 2 pi f, gamma = A (2 pi f)^2 / g); throws RequestError (BAD_REQUEST)
// naming the allowed fields for an unknown one.
std::string spec_field_text(const proto::JobSpec& spec, const std::string& field);

// {"by": [...], "rows": [{"key": {field: text}, "count": n, "jobs": [ids],
//   "values": {"ndt_bulk.c": {"mean": m, "sd": s, "n": k, "fit_error": mean standard error of
//   the k fits, "r_squared_min": lowest R² among them, "left_out": [{"job", "value",
//   "r_squared"}], "failed": [ids of the group's jobs whose fit gave no value]}, ...}}]}
// ordered by key. n counts the averaged fits; a fit with R² < 0 is listed in left_out
// instead; "with_poor_fits": {"mean", "sd", "n"} averages those too. mean is null when
// nothing was averaged.
nlohmann::json fit_table(const std::vector<std::shared_ptr<const FitRow>>& rows, const std::vector<std::string>& by);

}  // namespace pileflow::server
