#pragma once
// The SQLite store: jobs, the append-only event log and results. WAL journal, foreign
// keys, synchronous=FULL, versioned migrations (schema.cpp). One connection guarded by a
// mutex: the poll loop and the workers share it.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/analysis/measurements.h"
#include "core/job/run.h"
#include "pileflow.pb.h"
#include "server/sqlite.h"

namespace pileflow::server {

struct SubmitOutcome {
  std::int64_t id = 0;
  bool existed = false;
  std::string note;  // why an identical spec with a stored result runs anew (another physics version)
};

struct ListFilter {
  std::string state, owner, preset;
  std::uint32_t limit = 50;
  std::int64_t before_id = 0;  // 0: from the newest
};

// The first queued job of one owner, and how many of theirs run now.
struct OwnerQueue {
  std::string owner;
  std::int64_t first_queued_id = 0;
  int running = 0;
};

// One succeeded job's inputs to `table`. A succeeded job never changes, so the store
// keeps these in memory once read.
struct FitRow {
  std::int64_t job_id = 0;
  proto::JobSpec spec;
  double repose_slope = 0;
  // Fitted parameters ("ndt_bulk.c") and per-job scalars ("repose_slope") by name
  // (core/analysis/result_schema.h).
  std::map<std::string, double> values;
  // Per value, its fit's standard error and R² (NaN where not stored): the table says
  // how sure each number is and leaves out fits that explain less than nothing.
  struct Quality {
    double std_error = std::numeric_limits<double>::quiet_NaN();
    double r_squared = std::numeric_limits<double>::quiet_NaN();
  };
  std::map<std::string, Quality> quality;
};

enum class CancelOutcome { cancelled, running, already_finished };

class Store {
 public:
  explicit Store(const std::filesystem::path& path);

  int schema_version();

  // Specs must be validated. Identical specs (same spec_hash) that are queued, running or
  // succeeded with this build's physics version are returned instead of new jobs unless
  // force; a succeeded one of another physics version is kept and the spec runs anew (the
  // outcome's note says why). One transaction for all.
  // With a request_id, the first answer to (owner, request_id) is kept, and a later submit
  // with the same pair returns it unchanged and queues nothing.
  std::vector<SubmitOutcome> submit(const std::vector<proto::JobSpec>& specs, const std::string& owner,
                                    bool force, const std::string& request_id = {});

  std::optional<proto::JobInfo> job(std::int64_t id, bool with_result);
  std::vector<proto::JobInfo> list(const ListFilter& filter);

  void append_event(std::int64_t job_id, const std::string& kind, const std::string& message,
                    double sim_time_s = 0.0);
  // job_id 0: all jobs.
  std::vector<proto::Event> events(std::int64_t job_id, std::int64_t after_id, std::uint32_t limit);

  // Scheduler view: owners with queued jobs.
  std::vector<OwnerQueue> queued_by_owner();
  // queued -> running (attempts + 1); nullopt if the job was no longer queued.
  std::optional<proto::JobInfo> start(std::int64_t id);
  void set_progress(std::int64_t id, double fraction, const std::string& stage);
  // running -> succeeded with the whole result set in one transaction.
  void finish_succeeded(std::int64_t id, const job::Output& output);
  void finish_failed(std::int64_t id, const std::string& message);
  void finish_cancelled(std::int64_t id);
  // running -> queued (daemon shutting down); the checkpoint lets it resume.
  void requeue(std::int64_t id, const std::string& reason);
  // After a crash: every job left running goes back to queued. Returns their ids.
  std::vector<std::int64_t> recover_after_crash();
  // queued -> cancelled at once; running jobs are left for the worker to stop.
  CancelOutcome cancel(std::int64_t id);

  std::map<std::string, std::string> files(std::int64_t id);
  // Succeeded jobs with their fits; preset empty: all.
  std::vector<std::shared_ptr<const FitRow>> fit_rows(const std::string& preset);

  // The typed measurement rows of these jobs (SPEC §7), in stored order; NULL reads as NaN.
  // A job with none is absent from the map.
  std::map<std::int64_t, std::vector<analysis::MeasurementRow>> measurements(const std::vector<std::int64_t>& job_ids);

  // "ok" or SQLite's list of problems.
  std::string integrity_check();

 private:
  void append_event_locked(std::int64_t job_id, const std::string& kind, const std::string& message,
                           double sim_time_s);
  void set_state_locked(std::int64_t id, std::string_view from, std::string_view to, const std::string& message);

  void load_fit_rows_locked(const std::vector<std::int64_t>& missing);

  std::mutex mutex_;
  Database db_;
  std::map<std::int64_t, std::shared_ptr<const FitRow>> fit_rows_;  // succeeded jobs, by id
};

double unix_now();

}  // namespace pileflow::server
