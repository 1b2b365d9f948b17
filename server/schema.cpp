#include "server/schema.h"

#include <array>
#include <set>
#include <string>

#include "core/analysis/result_schema.h"

namespace pileflow::server {
namespace {

// Migration i brings the store from version i to i + 1. Append; never edit a shipped one.
constexpr std::array kMigrations = {
    R"sql(
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY,
  state TEXT NOT NULL CHECK (state IN ('queued','running','succeeded','failed','cancelled')),
  owner TEXT NOT NULL,
  preset TEXT NOT NULL,
  spec BLOB NOT NULL,
  spec_hash TEXT NOT NULL,
  progress REAL NOT NULL DEFAULT 0,
  stage TEXT NOT NULL DEFAULT '',
  error TEXT NOT NULL DEFAULT '',
  attempts INTEGER NOT NULL DEFAULT 0,
  submitted_unix REAL NOT NULL,
  started_unix REAL,
  finished_unix REAL
);
CREATE INDEX jobs_by_state ON jobs(state, id);
CREATE INDEX jobs_by_owner ON jobs(owner, id);
CREATE INDEX jobs_by_preset ON jobs(preset, id);
CREATE INDEX jobs_by_hash ON jobs(spec_hash);

CREATE TABLE events (
  id INTEGER PRIMARY KEY,
  job_id INTEGER REFERENCES jobs(id),
  wall_time_unix REAL NOT NULL,
  kind TEXT NOT NULL,
  message TEXT NOT NULL,
  sim_time_s REAL NOT NULL DEFAULT 0
);
CREATE INDEX events_by_job ON events(job_id, id);
CREATE TRIGGER events_append_only_update BEFORE UPDATE ON events
  BEGIN SELECT RAISE(ABORT, 'events are append-only'); END;
CREATE TRIGGER events_append_only_delete BEFORE DELETE ON events
  BEGIN SELECT RAISE(ABORT, 'events are append-only'); END;

CREATE TABLE results (
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id),
  result BLOB NOT NULL,
  state_hash TEXT NOT NULL,
  repose_slope REAL,
  grains_initial INTEGER NOT NULL,
  grains_removed INTEGER NOT NULL,
  wall_s REAL NOT NULL,
  summary_json TEXT NOT NULL
);

CREATE TABLE fits (
  job_id INTEGER NOT NULL REFERENCES results(job_id),
  fit TEXT NOT NULL,
  parameter TEXT NOT NULL,
  value REAL,
  std_error REAL,
  points_used INTEGER NOT NULL,
  chi2_per_dof REAL,
  r_squared REAL,
  PRIMARY KEY (job_id, fit, parameter)
);

CREATE TABLE measurements (
  job_id INTEGER NOT NULL REFERENCES results(job_id),
  t_s REAL, r_mm REAL, h_mm REAL, slope REAL, q_mm2_s REAL,
  v_bar_mm_s REAL, v_t0_mm_s REAL, h_s_mm REAL
);
CREATE INDEX measurements_by_job ON measurements(job_id);

-- profiles.csv, velocity_profiles.csv, measurements.csv and fits.json as the core wrote them.
CREATE TABLE result_files (
  job_id INTEGER NOT NULL REFERENCES results(job_id),
  name TEXT NOT NULL,
  content BLOB NOT NULL,
  PRIMARY KEY (job_id, name)
);
)sql",
    // 1 -> 2: provenance of every result (which build computed it). Results stored before
    // have physics version 0 and empty provenance: they stay queryable, but a new submit of
    // their spec runs anew (the identical-spec cache keys on the physics version).
    R"sql(
ALTER TABLE results ADD COLUMN physics_version INTEGER NOT NULL DEFAULT 0;
ALTER TABLE results ADD COLUMN pileflow_version TEXT NOT NULL DEFAULT '';
ALTER TABLE results ADD COLUMN revision TEXT NOT NULL DEFAULT '';
ALTER TABLE results ADD COLUMN compiler TEXT NOT NULL DEFAULT '';
ALTER TABLE results ADD COLUMN flags TEXT NOT NULL DEFAULT '';
)sql",
    // 2 -> 3: the answers to submits that carried a request id, so that a retry of one
    // returns the first answer instead of queueing its jobs again. Written in the submit's
    // own transaction; pruned after protocol::kRequestIdKeep.
    R"sql(
CREATE TABLE submit_requests (
  owner TEXT NOT NULL,
  request_id TEXT NOT NULL,
  answer TEXT NOT NULL,
  created_unix REAL NOT NULL,
  PRIMARY KEY (owner, request_id)
);
CREATE INDEX submit_requests_by_age ON submit_requests(created_unix);
)sql",
    // 3 -> 4: the two measurement columns the fits' admission and weights need (the lowest
    // h in each slope window, v_t0's error), so that tables across jobs admit the points
    // each job's own fits admitted. NULL in rows stored before.
    R"sql(
ALTER TABLE measurements ADD COLUMN v_t0_err_mm_s REAL;
ALTER TABLE measurements ADD COLUMN slope_window_lowest_h_mm REAL;
)sql",
    // 4 -> 5: per-job scalars by name (core/analysis/result_schema.h), so that a new one
    // needs no column of its own; the repose slope of every stored result is copied in.
    // Measurement columns are reconciled with the schema on every open (below), not here.
    R"sql(
CREATE TABLE scalars (
  job_id INTEGER NOT NULL REFERENCES results(job_id),
  name TEXT NOT NULL,
  value REAL,
  PRIMARY KEY (job_id, name)
);
INSERT INTO scalars (job_id, name, value) SELECT job_id, 'repose_slope', repose_slope FROM results;
)sql",
};

int user_version(Database& db) {
  auto statement = db.prepare("PRAGMA user_version");
  statement.step();
  return static_cast<int>(statement.column_int(0));
}

}  // namespace

int latest_schema_version() { return static_cast<int>(kMigrations.size()); }

void migrate(Database& db) {
  const int found = user_version(db);
  if (found > latest_schema_version()) {
    throw StoreError("the store has schema version " + std::to_string(found) + " but this pileflowd knows up to " +
                     std::to_string(latest_schema_version()) + "; use a newer pileflowd");
  }
  for (int version = found; version < latest_schema_version(); ++version) {
    Transaction transaction(db);
    db.exec(kMigrations[static_cast<std::size_t>(version)]);
    db.exec("PRAGMA user_version = " + std::to_string(version + 1));
    transaction.commit();
  }
  reconcile_measurement_columns(db);
}

void reconcile_measurement_columns(Database& db) {
  std::set<std::string> present;
  {
    auto info = db.prepare("PRAGMA table_info(measurements)");
    while (info.step()) present.insert(info.column_text(1));
  }
  Transaction transaction(db);
  for (const auto& column : analysis::schema::measurement_columns()) {
    const std::string name(column.name);
    if (present.count(name)) continue;
    db.exec("ALTER TABLE measurements ADD COLUMN \"" + name + "\" REAL");
  }
  transaction.commit();
}

}  // namespace pileflow::server
