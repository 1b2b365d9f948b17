// `pileflow worker`: runs jobs of a pileflowd elsewhere (a Slurm node, another machine).
// It takes a job, runs it on the core with its threads, and streams progress, events and
// checkpoints back from a second thread (also the heartbeat); then it hands in the
// outcome. SIGTERM (scancel, preemption) makes the job checkpoint and go back to the queue.
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <iostream>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "client/cmd_common.h"
#include "client/command.h"
#include "core/job/run.h"
#include "core/ndt/profile_transfer.h"

namespace pileflow::client {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// How often the worker reports (and so proves it is alive).
constexpr auto kReportInterval = 500ms;
// A pull worker with nothing to do asks again after this long.
constexpr auto kIdlePause = 500ms;

std::atomic<bool> stop_requested{false};
extern "C" void request_stop(int) { stop_requested = true; }

struct WorkerArgs {
  CommonOptions common;
  std::int64_t job = 0;
  bool pull = false;
  int threads = 0;
};

std::string host_name() {
  char buffer[256] = {};
  if (::gethostname(buffer, sizeof buffer - 1) != 0) return "unknown";
  return buffer;
}

std::string environment(const char* name) {
  const char* value = std::getenv(name);
  return value ? value : "";
}

void log(const std::string& line) { std::cerr << "pileflow worker: " << line << std::endl; }

// What the job produced since the last report; the hooks fill it, the reporter empties it.
struct Pending {
  std::mutex mutex;
  double progress = 0;
  std::string stage;
  std::vector<proto::Event> events;
  std::string checkpoint;
  double checkpoint_sim_time_s = 0;
  double sim_time_s = 0;
};

class JobRun {
 public:
  JobRun(const WorkerArgs& args, const proto::WorkerTask& task)
      : args_(args), task_(task), tag_("job " + std::to_string(task.job_id()) + " attempt " + std::to_string(task.attempt())) {}

  // The exit status of the worker for this job.
  int run(Connection& connection) {
    std::thread reporter([this] { report_loop(); });
    proto::WorkerFinishRequest finish;
    finish.set_job_id(task_.job_id());
    finish.set_attempt(task_.attempt());
    try {
      job::Output output = run_core();
      output.result.set_summary_json(output.summary.dump());
      finish.set_outcome("succeeded");
      *finish.mutable_result() = std::move(output.result);
      for (auto& [name, content] : output.files) (*finish.mutable_files())[name] = std::move(content);
      log(tag_ + ": succeeded, state_hash " + finish.result().state_hash());
    } catch (const job::Cancelled&) {
      finish.set_outcome("cancelled");
      log(tag_ + ": cancelled");
    } catch (const job::Interrupted&) {
      finish.set_outcome("interrupted");
      finish.set_error(given_up_ ? "given up by the daemon" : "the worker was told to stop (SIGTERM or SIGINT)");
      log(tag_ + ": interrupted, " + finish.error());
    } catch (const std::exception& e) {
      finish.set_outcome("failed");
      finish.set_error(e.what());
      log(tag_ + ": failed: " + std::string(e.what()));
    }
    {
      std::lock_guard lock(wake_mutex_);
      done_ = true;
    }
    wake_.notify_all();
    reporter.join();
    if (given_up_) {
      log(tag_ + ": the daemon gave this attempt up (" + given_up_reason_ + "); nothing is handed in");
      return kExitRefused;
    }
    {
      std::lock_guard lock(pending_.mutex);
      for (auto& event : pending_.events) *finish.add_events() = std::move(event);
      if (finish.outcome() == "interrupted") {
        finish.set_checkpoint(std::move(pending_.checkpoint));
        finish.set_checkpoint_sim_time_s(pending_.checkpoint_sim_time_s);
      }
    }
    proto::Request request;
    *request.mutable_worker_finish() = std::move(finish);
    const auto deadline = Clock::now() + heartbeat_timeout();
    for (;;) {
      try {
        connection.call(request);
        return request.worker_finish().outcome() == "succeeded" ? kExitOk : kExitJobFailed;
      } catch (const DaemonUnavailable& e) {
        if (Clock::now() > deadline) throw;
        log(tag_ + ": cannot hand in the outcome yet: " + std::string(e.what()));
      }
    }
  }

 private:
  std::chrono::duration<double> heartbeat_timeout() const {
    return std::chrono::duration<double>(task_.heartbeat_timeout_s() > 0 ? task_.heartbeat_timeout_s() : 30.0);
  }

  job::Output run_core() {
    job::Hooks hooks;
    hooks.progress = [this](const job::Progress& progress) {
      std::lock_guard lock(pending_.mutex);
      pending_.progress = progress.fraction;
      pending_.stage = progress.stage;
      pending_.sim_time_s = progress.sim_time_s;
    };
    hooks.event = [this](const job::EventNote& note) {
      std::lock_guard lock(pending_.mutex);
      auto& event = pending_.events.emplace_back();
      event.set_kind(note.kind);
      event.set_message(note.message);
      event.set_sim_time_s(note.sim_time_s);
    };
    hooks.cancelled = [this] { return cancel_.load(); };
    hooks.interrupted = [this] { return stop_requested.load() || given_up_.load(); };
    hooks.checkpoint = [this](std::string&& bytes) {
      std::lock_guard lock(pending_.mutex);
      pending_.checkpoint = std::move(bytes);
      pending_.checkpoint_sim_time_s = pending_.sim_time_s;
    };
    job::RunOptions options;
    options.threads = args_.threads > 0 ? args_.threads : std::max<int>(1, static_cast<int>(task_.threads()));
    const std::string resume = task_.checkpoint();
    if (!resume.empty()) options.resume = &resume;
    std::optional<ndt::SampledProfile> profile;
    if (!task_.initial_profile_csv().empty()) {
      profile = ndt::settled_profile_from_csv(task_.initial_profile_csv(), task_.spec().ndt_initial());
      options.initial_profile = &*profile;
    }
    log(tag_ + ": running on " + std::to_string(options.threads) + " thread(s)" +
        (resume.empty() ? "" : ", resuming from a checkpoint of " + std::to_string(resume.size()) + " bytes"));
    return job::run(task_.spec(), hooks, options);
  }

  void report_loop() {
    Connection connection(args_.common.resolved());
    auto last_heard = Clock::now();
    for (;;) {
      {
        std::unique_lock lock(wake_mutex_);
        if (wake_.wait_for(lock, kReportInterval, [this] { return done_; })) return;
      }
      proto::Request request;
      auto& report = *request.mutable_worker_report();
      report.set_job_id(task_.job_id());
      report.set_attempt(task_.attempt());
      {
        std::lock_guard lock(pending_.mutex);
        report.set_progress(pending_.progress);
        report.set_stage(pending_.stage);
        for (auto& event : pending_.events) *report.add_events() = std::move(event);
        pending_.events.clear();
        report.set_checkpoint(std::move(pending_.checkpoint));
        pending_.checkpoint.clear();
        report.set_checkpoint_sim_time_s(pending_.checkpoint_sim_time_s);
      }
      try {
        const auto reply = connection.call(request);
        last_heard = Clock::now();
        if (reply.cancel_job()) cancel_ = true;
      } catch (const RequestRefused& e) {
        given_up_reason_ = e.what();
        given_up_ = true;
        return;
      } catch (const DaemonUnavailable& e) {
        // Keep what was not delivered (a newer checkpoint replaces an older one).
        std::lock_guard lock(pending_.mutex);
        auto& events = *report.mutable_events();
        pending_.events.insert(pending_.events.begin(), std::make_move_iterator(events.begin()),
                               std::make_move_iterator(events.end()));
        if (pending_.checkpoint.empty()) pending_.checkpoint = report.checkpoint();
        if (Clock::now() - last_heard > heartbeat_timeout() + 30s) {
          given_up_reason_ = std::string("no daemon reached for longer than its heartbeat timeout: ") + e.what();
          given_up_ = true;
          return;
        }
      }
    }
  }

  const WorkerArgs& args_;
  const proto::WorkerTask& task_;
  const std::string tag_;
  Pending pending_;
  std::atomic<bool> cancel_{false};
  std::atomic<bool> given_up_{false};
  std::string given_up_reason_;  // written before given_up_ turns true
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  bool done_ = false;
};

// One take; nullopt when nothing is queued.
std::optional<proto::WorkerTask> take(Connection& connection, std::int64_t job_id) {
  proto::Request request;
  auto& take = *request.mutable_worker_take();
  take.set_job_id(job_id);
  take.set_node(host_name());
  take.set_worker(host_name() + ":" + std::to_string(::getpid()));
  take.set_slurm_job_id(environment("SLURM_JOB_ID"));
  const auto reply = connection.call(request);
  if (!reply.has_task()) return std::nullopt;
  return reply.task();
}

int run_worker(const WorkerArgs& args) {
  if (args.pull == (args.job != 0)) throw std::invalid_argument("pileflow worker needs either --job ID or --pull");
  if (args.job < 0) throw std::invalid_argument("--job: a job id is a positive integer, not " + std::to_string(args.job));
  if (args.threads < 0) throw std::invalid_argument("--threads: at least 1 (or 0: the daemon's count), not " + std::to_string(args.threads));
  struct sigaction action {};
  action.sa_handler = request_stop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  Connection connection(args.common.resolved());
  if (!args.pull) {
    const auto task = take(connection, args.job);
    if (!task) throw std::runtime_error("job " + std::to_string(args.job) + " was not handed out");
    JobRun run(args, *task);
    return run.run(connection);
  }
  log("pulling jobs from " + connection.endpoint() + " until SIGTERM or SIGINT");
  int last_status = kExitOk;
  bool reached = false;
  while (!stop_requested) {
    std::optional<proto::WorkerTask> task;
    try {
      task = take(connection, 0);
      reached = true;
    } catch (const DaemonUnavailable& e) {
      if (!reached) throw;  // never reached it (or our key is refused): say so and stop
      log(e.what());        // the daemon may be restarting: keep asking
    }
    if (!task) {
      std::this_thread::sleep_for(kIdlePause);
      continue;
    }
    JobRun run(args, *task);
    last_status = run.run(connection);
  }
  log("stopped");
  return last_status == kExitJobFailed ? kExitOk : last_status;
}

void register_worker(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<WorkerArgs>();
  auto* command = app.add_subcommand("worker", "run jobs of a pileflowd here: one (--job ID, as Slurm starts it) or "
                                               "queued ones until stopped (--pull)");
  add_common_options(*command, args->common);
  command->add_option("--job", args->job, "run this job (a queued one, or the one a Slurm batch job was made for)");
  command->add_flag("--pull", args->pull, "take queued jobs one after another until SIGTERM or SIGINT");
  command->add_option("--threads", args->threads, "threads per job (default: the daemon's --threads-per-job)");
  command->callback([args, &exit_code] { run_guarded(exit_code, [&] { return run_worker(*args); }, "worker"); });
}

const RegisterCommand worker_command(register_worker);

}  // namespace
}  // namespace pileflow::client
