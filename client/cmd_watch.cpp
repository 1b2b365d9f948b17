// pileflow watch / wait / cancel: follow a job to its end, or stop it.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <thread>

#include "client/cmd_common.h"
#include "client/command.h"

namespace pileflow::client {
namespace {

struct FollowOptions {
  CommonOptions common;
  std::int64_t id = 0;
  double max_wait_s = 0;  // 0: no limit
};

std::string progress_bar(const proto::JobInfo& job) {
  constexpr int kWidth = 30;
  const double fraction = std::clamp(job.progress(), 0.0, 1.0);
  const int filled = static_cast<int>(fraction * kWidth + 0.5);
  char percent[16];
  std::snprintf(percent, sizeof percent, "%5.1f%%", 100.0 * fraction);
  return "job " + std::to_string(job.id()) + " [" + std::string(static_cast<std::size_t>(filled), '#') +
         std::string(static_cast<std::size_t>(kWidth - filled), '.') + "] " + percent + " " + job.state() +
         (job.stage().empty() || job.state() != "running" ? "" : " (" + job.stage() + ")");
}

int final_status(const proto::JobInfo& job) {
  if (job.state() == protocol::kSucceeded) return kExitOk;
  std::cerr << "pileflow: job " << job.id() << " " << job.state() << (job.error().empty() ? "" : ": " + job.error())
            << "\n";
  return kExitJobFailed;
}

class Deadline {
 public:
  explicit Deadline(double seconds)
      : end_(seconds > 0 ? std::optional(std::chrono::steady_clock::now() +
                                         std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                             std::chrono::duration<double>(seconds)))
                         : std::nullopt) {}
  void check(std::int64_t id, double seconds) const {
    if (end_ && std::chrono::steady_clock::now() > *end_) {
      throw std::runtime_error("job " + std::to_string(id) + " has not finished after --max-wait " +
                               std::to_string(seconds) + " s");
    }
  }

 private:
  std::optional<std::chrono::steady_clock::time_point> end_;
};

// Shows a progress bar and the job's events until it ends.
int watch(const FollowOptions& options) {
  Connection connection(options.common.resolved());
  const Deadline deadline(options.max_wait_s);
  const bool live = ::isatty(STDOUT_FILENO) && !options.common.json;
  std::int64_t after = 0;
  std::string last_bar;
  int last_decile = -1;
  for (;;) {
    proto::Request request;
    request.mutable_events()->set_job_id(options.id);
    request.mutable_events()->set_after_id(after);
    const auto events = connection.call(request);
    const auto job = show_job(connection, options.id);
    for (const auto& event : events.events()) {
      after = event.id();
      if (options.common.json) {
        std::cout << nlohmann::json{{"event", event_json(event)}}.dump() << "\n";
      } else {
        if (live && !last_bar.empty()) std::cout << "\r" << std::string(last_bar.size(), ' ') << "\r";
        std::cout << event_line(event) << "\n";
        last_bar.clear();
      }
    }
    const bool done = protocol::is_terminal_state(job.state());
    if (done && events.events_size() > 0) continue;  // drain the log before the last word
    if (!options.common.json) {
      const std::string bar = progress_bar(job);
      const int decile = static_cast<int>(job.progress() * 10);
      if (live && bar != last_bar) {
        std::cout << "\r" << bar << std::string(last_bar.size() > bar.size() ? last_bar.size() - bar.size() : 0, ' ')
                  << std::flush;
        last_bar = bar;
      } else if (!live && (decile != last_decile || done)) {
        std::cout << bar << "\n";
        last_decile = decile;
      }
    }
    if (done) {
      if (live) std::cout << "\n";
      if (options.common.json) std::cout << job_json(job, false).dump() << "\n";
      std::cout << std::flush;
      return final_status(job);
    }
    std::cout << std::flush;
    deadline.check(options.id, options.max_wait_s);
    std::this_thread::sleep_for(protocol::kPollInterval);
  }
}

int wait(const FollowOptions& options) {
  Connection connection(options.common.resolved());
  const Deadline deadline(options.max_wait_s);
  for (;;) {
    const auto job = show_job(connection, options.id);
    if (protocol::is_terminal_state(job.state())) {
      if (options.common.json) {
        std::cout << job_json(job, false).dump() << "\n";
      } else {
        std::cout << "job " << job.id() << " " << job.state() << "\n";
      }
      return final_status(job);
    }
    deadline.check(options.id, options.max_wait_s);
    std::this_thread::sleep_for(protocol::kPollInterval);
  }
}

void add_follow_options(CLI::App& command, FollowOptions& options) {
  command.add_option("id", options.id, "job id")->required();
  command.add_option("--max-wait", options.max_wait_s, "give up after this many seconds (default: no limit)");
  add_common_options(command, options.common);
}

void register_watch(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<FollowOptions>();
  auto* command = app.add_subcommand("watch", "progress bar and events of a job until it ends");
  add_follow_options(*command, *options);
  command->callback([options, &exit_code] { run_guarded(exit_code, [&] { return watch(*options); }); });
}

void register_wait(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<FollowOptions>();
  auto* command = app.add_subcommand("wait", "wait until a job ends; exit 0 only if it succeeded");
  add_follow_options(*command, *options);
  command->callback([options, &exit_code] { run_guarded(exit_code, [&] { return wait(*options); }); });
}

void register_cancel(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<FollowOptions>();
  auto* command = app.add_subcommand("cancel", "cancel a queued or running job (its owner or an admin)");
  command->add_option("id", options->id, "job id")->required();
  add_common_options(*command, options->common);
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      Connection connection(options->common.resolved());
      proto::Request request;
      request.mutable_cancel()->set_id(options->id);
      const auto reply = connection.call(request);
      if (options->common.json) {
        std::cout << nlohmann::json{{"id", options->id}, {"message", reply.message()}}.dump() << "\n";
      } else {
        std::cout << reply.message() << "\n";
      }
      return kExitOk;
    });
  });
}

const RegisterCommand watch_command(register_watch);
const RegisterCommand wait_command(register_wait);
const RegisterCommand cancel_command(register_cancel);

}  // namespace
}  // namespace pileflow::client
