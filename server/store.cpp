#include "server/store.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/analysis/result_schema.h"
#include "core/job/spec.h"
#include "core/util/build_info.h"
#include "proto/protocol.h"
#include "server/schema.h"

namespace pileflow::server {
namespace {

constexpr const char* kJobColumns =
    "id, state, owner, spec, spec_hash, progress, stage, error, attempts, submitted_unix, "
    "COALESCE(started_unix, 0), COALESCE(finished_unix, 0)";

proto::JobInfo read_job(const Statement& row) {
  proto::JobInfo info;
  info.set_id(row.column_int(0));
  info.set_state(row.column_text(1));
  info.set_owner(row.column_text(2));
  if (!info.mutable_spec()->ParseFromString(row.column_blob(3))) {
    throw StoreError("the stored spec of job " + std::to_string(info.id()) + " does not parse");
  }
  info.set_spec_hash(row.column_text(4));
  info.set_progress(row.column_double(5));
  info.set_stage(row.column_text(6));
  info.set_error(row.column_text(7));
  info.set_attempts(static_cast<std::uint32_t>(row.column_int(8)));
  info.set_submitted_unix(row.column_double(9));
  info.set_started_unix(row.column_double(10));
  info.set_finished_unix(row.column_double(11));
  return info;
}

void bind_finite(Statement& statement, int index, double value) {
  if (std::isfinite(value)) {
    statement.bind(index, value);
  } else {
    statement.bind_null(index);
  }
}

// The rows into the measurements table, every column of the schema by name.
void insert_measurements(Database& db, std::int64_t job_id, const std::vector<analysis::MeasurementRow>& rows) {
  const auto& columns = analysis::schema::measurement_columns();
  std::string names = "job_id", marks = "?";
  for (const auto& column : columns) names += ", \"" + std::string(column.name) + "\"", marks += ", ?";
  auto insert = db.prepare("INSERT INTO measurements (" + names + ") VALUES (" + marks + ")");
  for (const auto& row : rows) {
    insert.bind(1, job_id);
    for (std::size_t c = 0; c < columns.size(); ++c) bind_finite(insert, static_cast<int>(c) + 2, row.*columns[c].member);
    insert.run();
  }
}

// A result's measurement rows: its typed table, or for a result from a worker of an older
// build (no table), its measurements.csv.
std::vector<analysis::MeasurementRow> measurement_rows(const job::Output& output) {
  if (output.result.measurements().columns_size() > 0) return analysis::schema::from_table(output.result.measurements());
  if (auto m = output.files.find("measurements.csv"); m != output.files.end()) return analysis::schema::from_csv(m->second);
  return {};
}

}  // namespace

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

Store::Store(const std::filesystem::path& path) : db_(path.string()) {
  db_.exec("PRAGMA busy_timeout = 5000");
  {
    auto mode = db_.prepare("PRAGMA journal_mode = WAL");
    mode.step();
    if (mode.column_text(0) != "wal") {
      throw StoreError("the store " + path.string() + " cannot use a WAL journal (got " + mode.column_text(0) +
                       "); put it on a local file system");
    }
  }
  db_.exec("PRAGMA foreign_keys = ON");
  db_.exec("PRAGMA synchronous = FULL");
  // A lab's history is read far more than written: keep the hot pages in memory and read
  // the file through a memory map rather than one system call per page.
  db_.exec("PRAGMA cache_size = -65536");
  db_.exec("PRAGMA mmap_size = 1073741824");
  migrate(db_);
}

int Store::schema_version() {
  std::lock_guard lock(mutex_);
  auto statement = db_.prepare("PRAGMA user_version");
  statement.step();
  return static_cast<int>(statement.column_int(0));
}

std::vector<SubmitOutcome> Store::submit(const std::vector<proto::JobSpec>& specs, const std::string& owner,
                                         bool force, const std::string& request_id) {
  std::lock_guard lock(mutex_);
  Transaction transaction(db_);
  const double started = unix_now();
  if (!request_id.empty()) {
    auto prune = db_.prepare("DELETE FROM submit_requests WHERE created_unix < ?");
    prune.bind(1, started - std::chrono::duration<double>(protocol::kRequestIdKeep).count());
    prune.run();
    auto seen = db_.prepare("SELECT answer FROM submit_requests WHERE owner = ? AND request_id = ?");
    seen.bind(1, owner).bind(2, request_id);
    if (seen.step()) {
      std::vector<SubmitOutcome> first;
      for (const auto& o : nlohmann::json::parse(seen.column_text(0))) {
        first.push_back({o.at("id").get<std::int64_t>(), o.at("existed").get<bool>(), o.at("note").get<std::string>()});
      }
      return first;  // the transaction rolls back: nothing changed
    }
  }
  const auto physics = static_cast<std::int64_t>(util::kPhysicsVersion);
  auto find = db_.prepare(
      "SELECT j.id FROM jobs j LEFT JOIN results r ON r.job_id = j.id WHERE j.spec_hash = ?1 AND "
      "(j.state IN ('queued','running') OR (j.state = 'succeeded' AND r.physics_version = ?2)) "
      "ORDER BY (j.state = 'succeeded') DESC, j.id LIMIT 1");
  auto stale = db_.prepare(
      "SELECT j.id, r.physics_version, r.pileflow_version FROM jobs j JOIN results r ON r.job_id = j.id "
      "WHERE j.spec_hash = ?1 AND j.state = 'succeeded' ORDER BY j.id DESC LIMIT 1");
  auto insert = db_.prepare(
      "INSERT INTO jobs (state, owner, preset, spec, spec_hash, submitted_unix) VALUES ('queued', ?, ?, ?, ?, ?)");
  std::vector<SubmitOutcome> outcomes;
  outcomes.reserve(specs.size());
  const double now = unix_now();
  for (const auto& spec : specs) {
    const std::string hash = job::spec_hash(spec);
    std::string note;
    if (!force) {
      find.bind(1, hash).bind(2, physics);
      if (find.step()) {
        outcomes.push_back({find.column_int(0), true, {}});
        find.reset();
        continue;
      }
      find.reset();
      stale.bind(1, hash);
      if (stale.step()) {
        const std::string version = stale.column_text(2);
        note = "job " + std::to_string(stale.column_int(0)) + " has this spec's result from physics version " +
               std::to_string(stale.column_int(1)) + " (pileflow " + (version.empty() ? "unknown" : version) +
               "); this pileflowd has physics version " + std::to_string(physics) + ", so it runs anew";
      }
      stale.reset();
    }
    std::string bytes;
    spec.SerializeToString(&bytes);
    insert.bind(1, owner).bind(2, spec.preset()).bind_blob(3, bytes).bind(4, hash).bind(5, now);
    insert.run();
    const auto id = db_.last_insert_id();
    outcomes.push_back({id, false, note});
    append_event_locked(id, "state", "queued by " + owner + " (spec " + hash + ")" + (note.empty() ? "" : "; " + note),
                        0.0);
  }
  if (!request_id.empty()) {
    nlohmann::json answer = nlohmann::json::array();
    for (const auto& o : outcomes) answer.push_back({{"id", o.id}, {"existed", o.existed}, {"note", o.note}});
    auto remember = db_.prepare("INSERT INTO submit_requests (owner, request_id, answer, created_unix) VALUES (?, ?, ?, ?)");
    remember.bind(1, owner).bind(2, request_id).bind(3, answer.dump()).bind(4, started);
    remember.run();
  }
  transaction.commit();
  return outcomes;
}

std::optional<proto::JobInfo> Store::job(std::int64_t id, bool with_result) {
  std::lock_guard lock(mutex_);
  auto select = db_.prepare(std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?");
  select.bind(1, id);
  if (!select.step()) return std::nullopt;
  proto::JobInfo info = read_job(select);
  if (with_result) {
    auto result = db_.prepare("SELECT result FROM results WHERE job_id = ?");
    result.bind(1, id);
    if (result.step() && !info.mutable_result()->ParseFromString(result.column_blob(0))) {
      throw StoreError("the stored result of job " + std::to_string(id) + " does not parse");
    }
  }
  return info;
}

std::vector<proto::JobInfo> Store::list(const ListFilter& filter) {
  std::lock_guard lock(mutex_);
  std::string sql = std::string("SELECT ") + kJobColumns + " FROM jobs WHERE 1";
  if (!filter.state.empty()) sql += " AND state = ?1";
  if (!filter.owner.empty()) sql += " AND owner = ?2";
  if (!filter.preset.empty()) sql += " AND preset = ?3";
  if (filter.before_id > 0) sql += " AND id < ?4";
  sql += " ORDER BY id DESC LIMIT ?5";
  auto select = db_.prepare(sql);
  if (!filter.state.empty()) select.bind(1, filter.state);
  if (!filter.owner.empty()) select.bind(2, filter.owner);
  if (!filter.preset.empty()) select.bind(3, filter.preset);
  if (filter.before_id > 0) select.bind(4, filter.before_id);
  select.bind(5, static_cast<std::int64_t>(filter.limit));
  std::vector<proto::JobInfo> jobs;
  while (select.step()) jobs.push_back(read_job(select));
  return jobs;
}

void Store::append_event(std::int64_t job_id, const std::string& kind, const std::string& message,
                         double sim_time_s) {
  std::lock_guard lock(mutex_);
  append_event_locked(job_id, kind, message, sim_time_s);
}

void Store::append_event_locked(std::int64_t job_id, const std::string& kind, const std::string& message,
                                double sim_time_s) {
  auto insert =
      db_.prepare("INSERT INTO events (job_id, wall_time_unix, kind, message, sim_time_s) VALUES (?, ?, ?, ?, ?)");
  if (job_id > 0) {
    insert.bind(1, job_id);
  } else {
    insert.bind_null(1);
  }
  insert.bind(2, unix_now()).bind(3, kind).bind(4, message);
  bind_finite(insert, 5, sim_time_s);
  insert.run();
}

std::vector<proto::Event> Store::events(std::int64_t job_id, std::int64_t after_id, std::uint32_t limit) {
  std::lock_guard lock(mutex_);
  auto select = db_.prepare(
      job_id > 0 ? "SELECT id, job_id, wall_time_unix, kind, message, sim_time_s FROM events "
                   "WHERE job_id = ?1 AND id > ?2 ORDER BY id LIMIT ?3"
                 : "SELECT id, COALESCE(job_id, 0), wall_time_unix, kind, message, sim_time_s FROM events "
                   "WHERE id > ?2 ORDER BY id LIMIT ?3");
  if (job_id > 0) select.bind(1, job_id);
  select.bind(2, after_id).bind(3, static_cast<std::int64_t>(limit));
  std::vector<proto::Event> events;
  while (select.step()) {
    proto::Event& event = events.emplace_back();
    event.set_id(select.column_int(0));
    event.set_job_id(select.column_int(1));
    event.set_wall_time_unix(select.column_double(2));
    event.set_kind(select.column_text(3));
    event.set_message(select.column_text(4));
    event.set_sim_time_s(select.column_double(5));
  }
  return events;
}

std::vector<OwnerQueue> Store::queued_by_owner() {
  std::lock_guard lock(mutex_);
  auto select = db_.prepare(
      "SELECT q.owner, q.first_id, "
      "  (SELECT count(*) FROM jobs r WHERE r.state = 'running' AND r.owner = q.owner) "
      "FROM (SELECT owner, min(id) AS first_id FROM jobs WHERE state = 'queued' GROUP BY owner) q");
  std::vector<OwnerQueue> owners;
  while (select.step()) {
    owners.push_back({select.column_text(0), select.column_int(1), static_cast<int>(select.column_int(2))});
  }
  return owners;
}

std::optional<proto::JobInfo> Store::start(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction transaction(db_);
  auto update = db_.prepare(
      "UPDATE jobs SET state = 'running', attempts = attempts + 1, started_unix = ?, error = '' "
      "WHERE id = ? AND state = 'queued'");
  update.bind(1, unix_now()).bind(2, id);
  update.run();
  if (db_.changes() == 0) return std::nullopt;
  auto select = db_.prepare(std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?");
  select.bind(1, id);
  select.step();
  proto::JobInfo info = read_job(select);
  append_event_locked(id, "state", "running (attempt " + std::to_string(info.attempts()) + ")", 0.0);
  transaction.commit();
  return info;
}

void Store::set_progress(std::int64_t id, double fraction, const std::string& stage) {
  std::lock_guard lock(mutex_);
  auto update = db_.prepare("UPDATE jobs SET progress = ?, stage = ? WHERE id = ? AND state = 'running'");
  update.bind(1, std::isfinite(fraction) ? fraction : 0.0).bind(2, stage).bind(3, id);
  update.run();
}

void Store::set_state_locked(std::int64_t id, std::string_view from, std::string_view to,
                             const std::string& message) {
  auto update = db_.prepare(
      "UPDATE jobs SET state = ?, error = ?, "
      "finished_unix = CASE WHEN ? THEN ? ELSE NULL END, "
      "progress = CASE WHEN ? = 'succeeded' THEN 1.0 ELSE progress END "
      "WHERE id = ? AND state = ?");
  const bool terminal = protocol::is_terminal_state(to);
  update.bind(1, to).bind(2, to == protocol::kFailed ? message : std::string());
  update.bind(3, static_cast<std::int64_t>(terminal)).bind(4, unix_now()).bind(5, to);
  update.bind(6, id).bind(7, from);
  update.run();
  if (db_.changes() == 0) {
    throw StoreError("job " + std::to_string(id) + " is not " + std::string(from) + "; cannot make it " +
                     std::string(to));
  }
  append_event_locked(id, to == protocol::kFailed ? "failure" : "state",
                      message.empty() ? std::string(to) : std::string(to) + ": " + message, 0.0);
}

void Store::finish_succeeded(std::int64_t id, const job::Output& output) {
  std::lock_guard lock(mutex_);
  Transaction transaction(db_);
  proto::Result result = output.result;
  result.set_job_id(id);
  if (result.summary_json().empty()) result.set_summary_json(output.summary.dump());
  // The rows live in the measurements table, not twice.
  result.clear_measurements();
  // A result from a worker of an older build carries no scalars but its repose slope.
  if (result.scalars().empty()) (*result.mutable_scalars())["repose_slope"] = result.repose_slope();
  std::string bytes;
  result.SerializeToString(&bytes);
  auto insert = db_.prepare(
      "INSERT INTO results (job_id, result, state_hash, repose_slope, grains_initial, grains_removed, wall_s, "
      "summary_json, physics_version, pileflow_version, revision, compiler, flags) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  insert.bind(1, id).bind_blob(2, bytes).bind(3, result.state_hash());
  bind_finite(insert, 4, result.repose_slope());
  insert.bind(5, static_cast<std::int64_t>(result.grains_initial()));
  insert.bind(6, static_cast<std::int64_t>(result.grains_removed()));
  insert.bind(7, result.wall_s()).bind(8, result.summary_json());
  const proto::Provenance& p = result.provenance();
  insert.bind(9, static_cast<std::int64_t>(p.physics_version())).bind(10, p.version()).bind(11, p.revision());
  insert.bind(12, p.compiler()).bind(13, p.flags());
  insert.run();

  auto fit = db_.prepare(
      "INSERT OR REPLACE INTO fits (job_id, fit, parameter, value, std_error, points_used, chi2_per_dof, r_squared) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  for (const auto& f : result.fits()) {
    for (const auto& p : f.parameters()) {
      fit.bind(1, id).bind(2, f.name()).bind(3, p.name());
      bind_finite(fit, 4, p.value());
      bind_finite(fit, 5, p.std_error());
      fit.bind(6, static_cast<std::int64_t>(f.points_used()));
      bind_finite(fit, 7, f.chi2_per_dof());
      bind_finite(fit, 8, f.r_squared());
      fit.run();
    }
  }
  insert_measurements(db_, id, measurement_rows(output));
  auto scalar = db_.prepare("INSERT INTO scalars (job_id, name, value) VALUES (?, ?, ?)");
  for (const auto& [name, value] : result.scalars()) {
    scalar.bind(1, id).bind(2, name);
    bind_finite(scalar, 3, value);
    scalar.run();
  }
  auto file = db_.prepare("INSERT INTO result_files (job_id, name, content) VALUES (?, ?, ?)");
  for (const auto& [name, content] : output.files) {
    file.bind(1, id).bind(2, name).bind_blob(3, content);
    file.run();
  }
  set_state_locked(id, protocol::kRunning, protocol::kSucceeded,
                   "state_hash " + result.state_hash() + ", " + std::to_string(result.fits_size()) + " fits");
  transaction.commit();
}

void Store::finish_failed(std::int64_t id, const std::string& message) {
  std::lock_guard lock(mutex_);
  Transaction transaction(db_);
  set_state_locked(id, protocol::kRunning, protocol::kFailed, message);
  transaction.commit();
}

void Store::finish_cancelled(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction transaction(db_);
  set_state_locked(id, protocol::kRunning, protocol::kCancelled, "stopped while running");
  transaction.commit();
}

void Store::requeue(std::int64_t id, const std::string& reason) {
  std::lock_guard lock(mutex_);
  Transaction transaction(db_);
  set_state_locked(id, protocol::kRunning, protocol::kQueued, reason);
  transaction.commit();
}

std::vector<std::int64_t> Store::recover_after_crash() {
  std::lock_guard lock(mutex_);
  Transaction transaction(db_);
  std::vector<std::int64_t> ids;
  {
    auto select = db_.prepare("SELECT id FROM jobs WHERE state = 'running' ORDER BY id");
    while (select.step()) ids.push_back(select.column_int(0));
  }
  for (auto id : ids) {
    set_state_locked(id, protocol::kRunning, protocol::kQueued, "the daemon stopped while it ran; resumes");
  }
  transaction.commit();
  return ids;
}

CancelOutcome Store::cancel(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction transaction(db_);
  auto select = db_.prepare("SELECT state FROM jobs WHERE id = ?");
  select.bind(1, id);
  if (!select.step()) throw StoreError("no job " + std::to_string(id));
  const std::string state = select.column_text(0);
  if (state == protocol::kRunning) return CancelOutcome::running;
  if (state != protocol::kQueued) return CancelOutcome::already_finished;
  set_state_locked(id, protocol::kQueued, protocol::kCancelled, "before it started");
  transaction.commit();
  return CancelOutcome::cancelled;
}

std::map<std::string, std::string> Store::files(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto select = db_.prepare("SELECT name, content FROM result_files WHERE job_id = ? ORDER BY name");
  select.bind(1, id);
  std::map<std::string, std::string> files;
  while (select.step()) files.emplace(select.column_text(0), select.column_blob(1));
  return files;
}

std::vector<std::shared_ptr<const FitRow>> Store::fit_rows(const std::string& preset) {
  std::lock_guard lock(mutex_);
  std::vector<std::int64_t> succeeded, missing;
  {
    auto ids = db_.prepare("SELECT id FROM jobs WHERE state = 'succeeded' AND (?1 = '' OR preset = ?1) ORDER BY id");
    ids.bind(1, preset);
    while (ids.step()) {
      succeeded.push_back(ids.column_int(0));
      if (!fit_rows_.count(succeeded.back())) missing.push_back(succeeded.back());
    }
  }
  if (!missing.empty()) load_fit_rows_locked(missing);
  std::vector<std::shared_ptr<const FitRow>> rows;
  rows.reserve(succeeded.size());
  for (auto id : succeeded) {
    if (auto it = fit_rows_.find(id); it != fit_rows_.end()) rows.push_back(it->second);
  }
  return rows;
}

void Store::load_fit_rows_locked(const std::vector<std::int64_t>& missing) {
  // One pass in job order over the jobs from the first missing one on: a job's spec is
  // parsed once, at its first fit row.
  auto select = db_.prepare(
      "SELECT j.id, j.spec, r.repose_slope, f.fit, f.parameter, f.value, f.std_error, f.r_squared "
      "FROM jobs j JOIN results r ON r.job_id = j.id "
      "LEFT JOIN fits f ON f.job_id = j.id AND f.value IS NOT NULL "
      "WHERE j.state = 'succeeded' AND j.id >= ?1 ORDER BY j.id");
  select.bind(1, missing.front());
  // The per-job scalars, by name, beside the fits (a scalar has no fit quality).
  std::map<std::int64_t, std::map<std::string, double>> scalars;
  {
    auto by_job = db_.prepare("SELECT job_id, name, value FROM scalars WHERE job_id >= ?1 AND value IS NOT NULL");
    by_job.bind(1, missing.front());
    while (by_job.step()) scalars[by_job.column_int(0)][by_job.column_text(1)] = by_job.column_double(2);
  }
  std::shared_ptr<FitRow> row;
  auto keep = [&] {
    if (row) fit_rows_.emplace(row->job_id, std::move(row));
  };
  while (select.step()) {
    const std::int64_t id = select.column_int(0);
    if (!row || row->job_id != id) {
      keep();
      row = std::make_shared<FitRow>();
      row->job_id = id;
      row->spec.ParseFromString(select.column_blob(1));
      row->repose_slope = select.column_is_null(2) ? std::nan("") : select.column_double(2);
      if (auto it = scalars.find(id); it != scalars.end()) row->values = it->second;
    }
    if (!select.column_is_null(3)) {
      const std::string key = analysis::schema::fit_key(select.column_text(3), select.column_text(4));
      row->values[key] = select.column_double(5);
      auto& quality = row->quality[key];
      if (!select.column_is_null(6)) quality.std_error = select.column_double(6);
      if (!select.column_is_null(7)) quality.r_squared = select.column_double(7);
    }
  }
  keep();
}

std::map<std::int64_t, std::vector<analysis::MeasurementRow>> Store::measurements(
    const std::vector<std::int64_t>& job_ids) {
  std::lock_guard lock(mutex_);
  const auto& columns = analysis::schema::measurement_columns();
  std::string names;
  for (const auto& column : columns) names += (names.empty() ? "\"" : ", \"") + std::string(column.name) + "\"";
  auto select = db_.prepare("SELECT " + names + " FROM measurements WHERE job_id = ? ORDER BY rowid");
  std::map<std::int64_t, std::vector<analysis::MeasurementRow>> out;
  for (const std::int64_t id : job_ids) {
    select.reset();
    select.bind(1, id);
    while (select.step()) {
      analysis::MeasurementRow row;
      for (std::size_t c = 0; c < columns.size(); ++c) {
        const int i = static_cast<int>(c);
        row.*columns[c].member = select.column_is_null(i) ? analysis::not_available : select.column_double(i);
      }
      out[id].push_back(row);
    }
  }
  return out;
}

std::string Store::integrity_check() {
  std::lock_guard lock(mutex_);
  auto check = db_.prepare("PRAGMA integrity_check");
  std::string report;
  while (check.step()) report += std::string(report.empty() ? "" : "\n") + check.column_text(0);
  return report;
}

}  // namespace pileflow::server
