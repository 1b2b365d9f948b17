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
//   "values": {"ndt_bulk.c": {"mean": m, "sd": s, "n": k}, ...}}]} ordered by key.
nlohmann::json fit_table(const std::vector<std::shared_ptr<const FitRow>>& rows, const std::vector<std::string>& by);

}  // namespace pileflow::server
