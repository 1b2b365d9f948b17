#pragma once
// One description of what a job's result holds, read by everything that moves or shows it:
//
//  - measurement columns: the typed rows of docs/physics.md §7 (MeasurementRow), in the
//    order of measurements.csv. The CSV writer and reader, the proto table a result
//    travels in, the store's `measurements` table (its columns are reconciled with this
//    list when a store opens), the store's reads, plot and report all go through it;
//  - fit parameters: each fit's parameters as `pileflow table` shows them ("ndt_bulk.c");
//  - per-job scalars: one number per job (the repose slope, ...), computed here from the
//    finished job and carried in proto::Result.scalars, stored per name, averaged by
//    `pileflow table`, written by `pileflow export` (job.json) and the run summary.
//
// Adding a per-job quantity is one row in job_scalars() (result_schema.cpp) and, where the
// number is not yet in ScalarInputs, the line that computes it; a measurement column is a
// member of MeasurementRow, its row in measurement_columns() and the code that measures
// it. Nothing in the store, the table, export or the writers changes
// (tests/service/result_schema_test.cpp adds one of each kind and follows it through).
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/analysis/measurements.h"
#include "core/analysis/simulation.h"
#include "pileflow.pb.h"

namespace pileflow::analysis::schema {

struct MeasurementColumn {
  std::string_view name;  // CSV header, store column, proto column name
  std::string_view unit;
  std::string_view meaning;
  double MeasurementRow::*member;
};
// The columns of measurements.csv and of the store, in file order.
const std::vector<MeasurementColumn>& measurement_columns();

struct FitParameter {
  std::string_view key;    // "fit.parameter", as the fits table and `pileflow table --json` name it
  std::string_view title;  // column title in `pileflow table`
  std::string_view meaning;
};
const std::vector<FitParameter>& fit_parameters();
// "fit.parameter": how the store, the table and its JSON name a fitted value.
std::string fit_key(std::string_view fit, std::string_view parameter);

// What a per-job scalar may be computed from: the finished job's spec, its result's run
// numbers (repose slope, grains, steps, ...) and its analysis.
struct ScalarInputs {
  const proto::JobSpec& spec;
  const proto::Result& result;
  const AnalysisResult& analysis;
};
struct JobScalar {
  std::string_view name;  // key in Result.scalars, the store and the table
  std::string_view title;
  std::string_view unit;
  std::string_view meaning;
  double (*value)(const ScalarInputs&);  // NaN where the job has none
};
const std::vector<JobScalar>& job_scalars();
// The schema's scalar of that name, if any (titles and meanings for names a store holds).
const JobScalar* find_job_scalar(std::string_view name);

// Every column of every row, row-major, NaN kept (proto doubles carry NaN).
proto::MeasurementTable to_table(const std::vector<MeasurementRow>& rows);
// The rows of a table, by column name: a column the schema does not know is ignored, one
// the table lacks reads NaN (a result from an older build).
std::vector<MeasurementRow> from_table(const proto::MeasurementTable& table);

// measurements.csv, every schema column in order.
std::string to_csv(const std::vector<MeasurementRow>& rows);
// measurements.csv back into rows, by column name, as from_table; empty cells, "nan" and
// text read NaN.
std::vector<MeasurementRow> from_csv(const std::string& text);

// Result.scalars of a finished job, from every row of `scalars` (the schema's by default).
void fill_scalars(const ScalarInputs& inputs, proto::Result& result,
                  const std::vector<JobScalar>& scalars = job_scalars());
// {name: value or null} of a result's scalars, for JSON outputs.
nlohmann::json scalars_json(const proto::Result& result);

}  // namespace pileflow::analysis::schema
