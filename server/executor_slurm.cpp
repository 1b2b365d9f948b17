#include "server/executor_slurm.h"

#include <fcntl.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <map>
#include <sstream>
#include <stdexcept>

extern char** environ;

namespace pileflow::server {
namespace {

using namespace std::chrono_literals;

// squeue is asked at most this often.
constexpr auto kFollowInterval = 2s;
// A job whose Slurm jobs end this many times in a row before a worker reaches the daemon
// fails instead of going round again (a node without pileflow, an unreachable endpoint).
constexpr int kMostUnreachedStarts = 3;

std::string shell_quoted(const std::string& word) {
  std::string quoted = "'";
  for (char c : word) {
    if (c == '\'') {
      quoted += "'\\''";
    } else {
      quoted += c;
    }
  }
  return quoted + "'";
}

bool slurm_state_ended(const std::string& state) {
  static const std::set<std::string> ended = {"COMPLETED", "CANCELLED", "FAILED",    "TIMEOUT",
                                              "PREEMPTED", "NODE_FAIL", "BOOT_FAIL", "DEADLINE",
                                              "OUT_OF_MEMORY", "REVOKED", "SPECIAL_EXIT"};
  // scontrol may say "CANCELLED by 0"; squeue says CANCELLED.
  return ended.count(state.substr(0, state.find(' '))) > 0;
}

std::string first_line(const std::string& text) {
  const auto end = text.find('\n');
  return end == std::string::npos ? text : text.substr(0, end);
}

}  // namespace

CommandOutput run_command(const std::vector<std::string>& argv) {
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], STDERR_FILENO);
  std::vector<char*> args;
  std::vector<std::string> copy = argv;
  for (auto& a : copy) args.push_back(a.data());
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, copy[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (rc != 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    throw std::runtime_error("cannot run " + argv[0] + ": " + std::strerror(rc) +
                             (rc == ENOENT ? " (is it on the PATH?)" : ""));
  }
  CommandOutput output;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&output.out, &output.err};
  int open_pipes = 2;
  char buffer[4096];
  while (open_pipes > 0) {
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t n = ::read(fds[i].fd, buffer, sizeof buffer);
      if (n > 0) {
        sinks[i]->append(buffer, static_cast<std::size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        ::close(fds[i].fd);
        fds[i].fd = -1;
        --open_pipes;
      }
    }
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  output.status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return output;
}

std::string scontrol_field(const std::string& line, const std::string& key) {
  std::istringstream words(line);
  std::string word;
  while (words >> word) {
    if (word.rfind(key + "=", 0) == 0) return word.substr(key.size() + 1);
  }
  return {};
}

SlurmExecutor::SlurmExecutor(SlurmConfig config, RemoteJobs& remote) : config_(std::move(config)), remote_(remote) {
  if (config_.max_jobs < 1) {
    throw std::invalid_argument("--slurm-max-jobs must be at least 1, not " + std::to_string(config_.max_jobs));
  }
  std::filesystem::create_directories(config_.output_directory);
  // sbatch on the PATH and a controller that answers; otherwise the daemon does not start.
  const auto ping = run_command({"scontrol", "ping"});
  if (ping.status != 0 || ping.out.find("is UP") == std::string::npos) {
    throw std::runtime_error("--executor slurm: `scontrol ping` finds no Slurm controller (" +
                             first_line(ping.out + ping.err) +
                             "); is SLURM_CONF set, or slurm.conf in its usual place?");
  }
}

int SlurmExecutor::active() const {
  int count = 0;
  for (const auto& [id, lease] : remote_.leases()) count += lease.slurm_job_id.empty() ? 0 : 1;
  return count;
}

bool SlurmExecutor::submit(const proto::JobInfo& job, Store& store) {
  const std::string id = std::to_string(job.id());
  std::string command = "exec " + shell_quoted(config_.worker_command) + " worker --endpoint " +
                        shell_quoted(config_.worker_endpoint) + " --job " + id;
  if (!config_.worker_key.empty()) {
    command += " --key " + shell_quoted(config_.worker_key) + " --server-key " + shell_quoted(config_.server_public_key);
  }
  std::vector<std::string> argv = {"sbatch",
                                   "--parsable",
                                   "--job-name=pileflow-" + id,
                                   "--ntasks=1",
                                   "--cpus-per-task=" + std::to_string(config_.threads),
                                   // The daemon requeues; Slurm must not start the same attempt twice.
                                   "--no-requeue",
                                   "--output=" + (config_.output_directory / ("job-" + id + "-slurm-%j.out")).string()};
  if (!config_.partition.empty()) argv.push_back("--partition=" + config_.partition);
  argv.insert(argv.end(), config_.extra.begin(), config_.extra.end());
  argv.push_back("--wrap=" + command);
  CommandOutput output;
  try {
    output = run_command(argv);
  } catch (const std::exception& e) {
    store.finish_failed(job.id(), std::string("sbatch: ") + e.what());
    return false;
  }
  const std::string slurm_id = first_line(output.out).substr(0, first_line(output.out).find(';'));
  if (output.status != 0 || slurm_id.empty() || slurm_id.find_first_not_of("0123456789_") != std::string::npos) {
    store.finish_failed(job.id(), "sbatch refused the job (exit " + std::to_string(output.status) +
                                      "): " + first_line(output.err + output.out));
    return false;
  }
  remote_.expect(job, slurm_id);
  store.append_event(job.id(), "slurm", "submitted as Slurm job " + slurm_id + " (--cpus-per-task=" +
                                            std::to_string(config_.threads) + ")");
  return true;
}

void SlurmExecutor::follow() {
  const auto now = std::chrono::steady_clock::now();
  if (now < next_follow_) return;
  next_follow_ = now + kFollowInterval;
  std::map<std::string, std::int64_t> ours;  // Slurm job id -> pileflow job id
  for (const auto& [id, lease] : remote_.leases()) {
    if (!lease.slurm_job_id.empty()) ours[lease.slurm_job_id] = id;
  }
  if (ours.empty()) return;
  std::string list;
  for (const auto& [slurm_id, id] : ours) list += (list.empty() ? "" : ",") + slurm_id;
  std::map<std::string, std::pair<std::string, std::string>> seen;  // state, node
  try {
    const auto queue = run_command({"squeue", "-h", "-t", "all", "-o", "%i|%T|%N", "-j", list});
    std::istringstream lines(queue.out);
    std::string line;
    while (std::getline(lines, line)) {
      const auto a = line.find('|'), b = line.rfind('|');
      if (a == std::string::npos || a == b) continue;
      seen[line.substr(0, a)] = {line.substr(a + 1, b - a - 1), line.substr(b + 1)};
    }
    for (const auto& [slurm_id, id] : ours) {
      if (seen.count(slurm_id)) continue;
      const auto shown = run_command({"scontrol", "show", "job", "-o", slurm_id});
      if (shown.status == 0) {
        seen[slurm_id] = {scontrol_field(shown.out, "JobState"), scontrol_field(shown.out, "NodeList")};
      } else if ((shown.out + shown.err).find("Invalid job id") != std::string::npos) {
        seen[slurm_id] = {"GONE (no longer known to Slurm)", ""};
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "pileflowd: cannot ask Slurm about its jobs: " << e.what() << "\n";
    return;
  }
  for (const auto& [slurm_id, id] : ours) {
    const auto it = seen.find(slurm_id);
    if (it == seen.end()) continue;
    const auto& [state, node] = it->second;
    if (!node.empty() && node != "(null)") remote_.set_node(id, node);
    if (slurm_state_ended(state) || state.rfind("GONE", 0) == 0) ended(id, slurm_id, state);
  }
}

void SlurmExecutor::ended(std::int64_t job_id, const std::string& slurm_job_id, const std::string& state) {
  const auto it = remote_.leases().find(job_id);
  if (it == remote_.leases().end() || it->second.slurm_job_id != slurm_job_id) return;
  const bool ours = cancelled_by_us_.count(slurm_job_id) > 0;
  cancelled_by_us_.erase(slurm_job_id);
  const bool reached = it->second.attached;
  const std::string output = (config_.output_directory / ("job-" + std::to_string(job_id) + "-slurm-" + slurm_job_id + ".out")).string();
  if (!reached && !it->second.cancel_requested && ++unreached_starts_[job_id] >= kMostUnreachedStarts) {
    unreached_starts_.erase(job_id);
    remote_.fail(job_id, "its last " + std::to_string(kMostUnreachedStarts) + " Slurm jobs ended (the last " +
                             slurm_job_id + ": " + state + ") before a worker reached the daemon at " +
                             config_.worker_endpoint + "; see " + output);
    return;
  }
  if (reached) unreached_starts_.erase(job_id);
  remote_.give_up(job_id, "Slurm job " + slurm_job_id + " ended " + state + (ours ? " (stopped by pileflowd)" : "") +
                              " without a result" + (reached ? "" : " before its worker reached the daemon; see " + output));
}

void SlurmExecutor::cancel(const Lease& lease) {
  if (lease.slurm_job_id.empty()) return;
  cancelled_by_us_.insert(lease.slurm_job_id);
  try {
    const auto output = run_command({"scancel", lease.slurm_job_id});
    if (output.status != 0) {
      std::cerr << "pileflowd: scancel " << lease.slurm_job_id << ": " << first_line(output.err) << "\n";
    }
  } catch (const std::exception& e) {
    std::cerr << "pileflowd: " << e.what() << "\n";
  }
}

void SlurmExecutor::cancel_stale(const std::vector<std::string>& slurm_job_ids) {
  for (const auto& id : slurm_job_ids) {
    if (id.empty()) continue;
    Lease lease;
    lease.slurm_job_id = id;
    cancel(lease);
    cancelled_by_us_.erase(id);
  }
}

}  // namespace pileflow::server
