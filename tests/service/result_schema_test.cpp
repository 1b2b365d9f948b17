// The typed result schema (core/analysis/result_schema.h): one list of measurement columns
// behind the CSV, the proto table, the store's columns, inserts and reads; per-job scalars
// that reach the store, `pileflow table` and `pileflow export` with no change to any of
// them; and the migration of a store written by the release before this schema.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "core/analysis/result_schema.h"
#include "core/analysis/writers.h"
#include "core/job/run.h"
#include "server/schema.h"
#include "server/sqlite.h"
#include "server/store.h"
#include "server/table.h"
#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

namespace schema = analysis::schema;
using server::Database;
using server::Store;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Rows with every column set to a distinct value, and some unavailable ones.
std::vector<analysis::MeasurementRow> sample_rows() {
  std::vector<analysis::MeasurementRow> rows(3);
  double value = 0.125;
  for (auto& row : rows) {
    for (const auto& column : schema::measurement_columns()) row.*column.member = (value += 1.0 / 3.0);
  }
  rows[1].v_t0_mm_s = kNaN;  // no velocity profile fit there
  rows[2].v_t0_err_mm_s = kNaN;
  rows[2].slope_window_lowest_h_mm = kNaN;
  return rows;
}

void expect_same_rows(const std::vector<analysis::MeasurementRow>& a, const std::vector<analysis::MeasurementRow>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (const auto& column : schema::measurement_columns()) {
      const double x = a[i].*column.member, y = b[i].*column.member;
      SCOPED_TRACE("row " + std::to_string(i) + " column " + std::string(column.name));
      if (std::isnan(x)) {
        EXPECT_TRUE(std::isnan(y)) << y;
      } else {
        EXPECT_EQ(x, y);  // bit for bit: the shortest round-trip text and REAL keep doubles
      }
    }
  }
}

std::vector<std::string> store_columns(const std::filesystem::path& path, const std::string& table) {
  Database db(path.string());
  auto info = db.prepare("PRAGMA table_info(" + table + ")");
  std::vector<std::string> names;
  while (info.step()) names.push_back(info.column_text(1));
  return names;
}

job::Output output_with_rows(const std::vector<analysis::MeasurementRow>& rows) {
  job::Output output;
  output.result.set_state_hash("0123456789abcdef");
  output.result.set_repose_slope(0.41);
  *output.result.mutable_measurements() = schema::to_table(rows);
  output.files["measurements.csv"] = analysis::measurements_csv(rows);
  return output;
}

std::int64_t store_finished(Store& store, const proto::JobSpec& spec, const job::Output& output) {
  const auto id = store.submit({spec}, "alice", true).at(0).id;
  EXPECT_TRUE(store.start(id));
  store.finish_succeeded(id, output);
  return id;
}

TEST(ResultSchema, OneListOfMeasurementColumnsBehindCsvTableAndStore) {
  const auto rows = sample_rows();
  // CSV: the header is the schema's names in order, and the reader gives the rows back.
  const std::string csv = analysis::measurements_csv(rows);
  std::string header;
  for (const auto& column : schema::measurement_columns()) {
    if (!header.empty()) header += ',';
    header += column.name;
  }
  EXPECT_EQ(csv.substr(0, csv.find('\n')), header);
  expect_same_rows(schema::from_csv(csv), rows);
  // The proto table a result travels in.
  expect_same_rows(schema::from_table(schema::to_table(rows)), rows);
  // A CSV with its columns in another order and one column missing reads by name.
  const std::string reordered = "h_mm,t_s,unknown_column\n2.5,0.1,9\n";
  const auto partial = schema::from_csv(reordered);
  ASSERT_EQ(partial.size(), 1U);
  EXPECT_EQ(partial[0].h_mm, 2.5);
  EXPECT_EQ(partial[0].t_s, 0.1);
  EXPECT_TRUE(std::isnan(partial[0].slope));

  TempDir dir;
  const auto path = dir / "s.sqlite";
  std::int64_t id = 0;
  {
    Store store(path);
    id = store_finished(store, tiny_spec(), output_with_rows(rows));
    // The store's reads give the same rows; NaN is stored as NULL and read back as NaN.
    expect_same_rows(store.measurements({id}).at(id), rows);
    // The Result is stored without the rows (they live in the measurements table).
    EXPECT_EQ(store.job(id, true)->result().measurements().values_size(), 0);
  }
  // The store's columns are the schema's, in order, after the job id.
  std::vector<std::string> expected = {"job_id"};
  for (const auto& column : schema::measurement_columns()) expected.emplace_back(column.name);
  EXPECT_EQ(store_columns(path, "measurements"), expected);
}

TEST(ResultSchema, AResultFromAnOlderWorkerIsStoredFromItsCsv) {
  // A worker of a build before the typed table sends measurements.csv only.
  const auto rows = sample_rows();
  job::Output output = output_with_rows(rows);
  output.result.clear_measurements();
  output.result.clear_scalars();
  TempDir dir;
  Store store(dir / "s.sqlite");
  const auto id = store_finished(store, tiny_spec(), output);
  expect_same_rows(store.measurements({id}).at(id), rows);
  const auto fit_rows = store.fit_rows("");
  ASSERT_EQ(fit_rows.size(), 1U);
  EXPECT_EQ(fit_rows[0]->values.at("repose_slope"), 0.41);
}

TEST(ResultSchema, AStoreLackingASchemaColumnGainsItWhenOpened) {
  // As when a build adds a measurement column: the store reconciles on open, no migration.
  TempDir dir;
  const auto path = dir / "s.sqlite";
  { Store store(path); }
  {
    Database db(path.string());
    db.exec("ALTER TABLE measurements DROP COLUMN slope_window_lowest_h_mm");
  }
  auto columns = store_columns(path, "measurements");
  ASSERT_EQ(std::count(columns.begin(), columns.end(), "slope_window_lowest_h_mm"), 0);
  Store store(path);
  columns = store_columns(path, "measurements");
  EXPECT_EQ(std::count(columns.begin(), columns.end(), "slope_window_lowest_h_mm"), 1);
  const auto rows = sample_rows();
  const auto id = store_finished(store, tiny_spec(), output_with_rows(rows));
  expect_same_rows(store.measurements({id}).at(id), rows);
}

// A per-job quantity this build does not have, declared here as a new row of the schema
// would be in result_schema.cpp: the fraction of the grains that left the disk.
double removed_fraction(const schema::ScalarInputs& in) {
  return static_cast<double>(in.result.grains_removed()) / static_cast<double>(in.result.grains_initial());
}

TEST(ResultSchema, ANewPerJobScalarReachesTheStoreTheTableAndExport) {
  std::vector<schema::JobScalar> scalars = schema::job_scalars();
  scalars.push_back({"removed_fraction", "removed", "1", "share of the grains that left the disk", &removed_fraction});

  TempDir dir;
  std::vector<double> fractions;
  std::vector<std::int64_t> ids;
  {
    Store store(dir / "pileflow.sqlite");
    for (int seed : {1, 2}) {
      proto::JobSpec spec = tiny_spec();
      spec.set_seed(static_cast<std::uint64_t>(seed));
      job::Output output = job::run(spec, {}, {});  // a real job of the core
      // Every parameter the core fits is one the schema names (the table's columns).
      for (const auto& fit : output.result.fits()) {
        for (const auto& parameter : fit.parameters()) {
          const std::string key = schema::fit_key(fit.name(), parameter.name());
          const auto& known = schema::fit_parameters();
          EXPECT_TRUE(std::any_of(known.begin(), known.end(), [&](const auto& p) { return p.key == key; })) << key;
        }
      }
      EXPECT_EQ(output.result.scalars().size(), schema::job_scalars().size());
      analysis::AnalysisResult analysis;
      analysis.measurements = schema::from_table(output.result.measurements());
      schema::fill_scalars({spec, output.result, analysis}, output.result, scalars);
      fractions.push_back(output.result.scalars().at("removed_fraction"));
      ids.push_back(store_finished(store, spec, output));
    }
  }
  ASSERT_TRUE(std::isfinite(fractions[0]) && std::isfinite(fractions[1]));

  // The store holds it by name.
  {
    Database db((dir / "pileflow.sqlite").string());
    auto select = db.prepare("SELECT value FROM scalars WHERE name = 'removed_fraction' ORDER BY job_id");
    for (double expected : fractions) {
      ASSERT_TRUE(select.step());
      EXPECT_EQ(select.column_double(0), expected);
    }
  }

  // `pileflow table` averages it over the replicates beside the fits, and prints it.
  Daemon daemon(dir);
  const auto table = daemon.client_json({"table", "--json"});
  ASSERT_EQ(table["rows"].size(), 1U) << table.dump();
  const auto& value = table["rows"][0]["values"]["removed_fraction"];
  EXPECT_EQ(value["n"], 2);
  EXPECT_DOUBLE_EQ(value["mean"].get<double>(), 0.5 * (fractions[0] + fractions[1]));
  EXPECT_DOUBLE_EQ(value["sd"].get<double>(), std::fabs(fractions[0] - fractions[1]) / std::sqrt(2.0));
  const auto printed = daemon.client({"table"});
  ASSERT_EQ(printed.exit_code, 0) << printed.err;
  EXPECT_NE(printed.out.find("removed_fraction"), std::string::npos) << printed.out;

  // `pileflow export` writes it with the job.
  const auto out = dir / "export";
  const auto exported = daemon.client({"export", std::to_string(ids[0]), "--out", out.string()});
  ASSERT_EQ(exported.exit_code, 0) << exported.err;
  std::ifstream job_file(out / "job.json");
  const auto job = nlohmann::json::parse(job_file);
  EXPECT_EQ(job["scalars"]["removed_fraction"].get<double>(), fractions[0]);
  EXPECT_TRUE(job["scalars"].contains("repose_slope"));
}

// A store written by pileflowd at revision 67f6e57 (schema 4, the store format of the
// release before the typed schema): two small-2d jobs (`pileflow sweep --preset small-2d
// --replicates 2 --set duration_s=1.5`), kept in tests/service/data.
TEST(ResultSchema, AStoreOfTheReleaseBeforeMigratesWithNothingLost) {
  TempDir dir;
  const auto path = dir / "s.sqlite";
  std::filesystem::copy_file(std::filesystem::path(PILEFLOW_SOURCE_DIR) / "tests/service/data/store-schema4.sqlite", path);
  auto count = [&](const std::string& table) {
    Database db(path.string());
    auto statement = db.prepare("SELECT count(*) FROM " + table);
    statement.step();
    return statement.column_int(0);
  };
  std::map<std::string, std::int64_t> before;
  for (const char* table : {"jobs", "events", "results", "fits", "measurements", "result_files"}) before[table] = count(table);
  ASSERT_GT(before["measurements"], 0);
  // The stored rows and fits, read with plain SQL before the migration.
  std::vector<std::vector<double>> raw_rows;
  std::map<std::pair<std::int64_t, std::string>, double> raw_fits;
  std::map<std::int64_t, double> raw_repose;
  {
    Database db(path.string());
    EXPECT_EQ([&] { auto v = db.prepare("PRAGMA user_version"); v.step(); return v.column_int(0); }(), 4);
    auto rows = db.prepare(
        "SELECT job_id, t_s, r_mm, h_mm, slope, q_mm2_s, v_bar_mm_s, v_t0_mm_s, h_s_mm, v_t0_err_mm_s, "
        "slope_window_lowest_h_mm FROM measurements ORDER BY rowid");
    while (rows.step()) {
      std::vector<double> row;
      for (int i = 0; i < 11; ++i) row.push_back(rows.column_is_null(i) ? kNaN : rows.column_double(i));
      raw_rows.push_back(row);
    }
    auto fits = db.prepare("SELECT job_id, fit || '.' || parameter, value FROM fits WHERE value IS NOT NULL");
    while (fits.step()) raw_fits[{fits.column_int(0), fits.column_text(1)}] = fits.column_double(2);
    auto repose = db.prepare("SELECT job_id, repose_slope FROM results");
    while (repose.step()) raw_repose[repose.column_int(0)] = repose.column_double(1);
  }

  Store store(path);
  EXPECT_EQ(store.schema_version(), server::latest_schema_version());
  EXPECT_EQ(store.integrity_check(), "ok");
  for (const auto& [table, rows] : before) EXPECT_EQ(count(table), rows) << table;
  // Every job's rows, typed, as they were stored.
  std::vector<std::int64_t> ids;
  for (const auto& [id, slope] : raw_repose) ids.push_back(id);
  const auto typed = store.measurements(ids);
  std::size_t next = 0;
  for (const auto id : ids) {
    for (const auto& row : typed.at(id)) {
      ASSERT_LT(next, raw_rows.size());
      const auto& raw = raw_rows[next++];
      EXPECT_EQ(raw[0], static_cast<double>(id));
      std::size_t c = 1;
      for (const auto& column : schema::measurement_columns()) {
        const double x = raw[c++], y = row.*column.member;
        EXPECT_TRUE(std::isnan(x) ? std::isnan(y) : x == y) << column.name << ": " << x << " vs " << y;
      }
    }
  }
  EXPECT_EQ(next, raw_rows.size());
  // The repose slope became a per-job scalar; the table reads it and the fits as before.
  const auto fit_rows = store.fit_rows("");
  ASSERT_EQ(fit_rows.size(), raw_repose.size());
  for (const auto& row : fit_rows) {
    EXPECT_EQ(row->values.at("repose_slope"), raw_repose.at(row->job_id));
    EXPECT_EQ(row->repose_slope, raw_repose.at(row->job_id));
    for (const auto& [key, value] : raw_fits) {
      if (key.first == row->job_id) {
        EXPECT_EQ(row->values.at(key.second), value) << key.second;
      }
    }
  }
  const auto table = server::fit_table(fit_rows, {"seed"});
  ASSERT_EQ(table["rows"].size(), 2U);
  for (const auto& row : table["rows"]) EXPECT_TRUE(row["values"].contains("repose_slope")) << row.dump();
  // The old results still parse, and a new one is stored beside them.
  for (const auto id : ids) EXPECT_TRUE(store.job(id, true)->has_result());
  const auto id = store_finished(store, tiny_spec(), output_with_rows(sample_rows()));
  expect_same_rows(store.measurements({id}).at(id), sample_rows());
}

}  // namespace
}  // namespace pileflow::testing
