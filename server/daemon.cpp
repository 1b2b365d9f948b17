#include "server/daemon.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <iostream>
#include <regex>
#include <stdexcept>
#include <vector>

#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "server/checkpoint_file.h"
#include "server/job_files.h"
#include "server/handlers.h"
#include "server/job_runner.h"
#include "proto/protocol.h"
#include "server/scheduler.h"
#include "server/store.h"
#include "server/worker_endpoint.h"
#include "server/worker_pool.h"
#include "server/zap.h"

namespace pileflow::server {
namespace {

using Clock = std::chrono::steady_clock;

// Larger requests are dropped by libzmq before they reach us.
constexpr std::int64_t kMaxRequestBytes = 64LL << 20;

// Lowers the calling thread's scheduling priority (Linux: the nice value is per thread)
// by `nice`. Built after the worker pool's threads, so the jobs keep the daemon's own
// priority, and before the first socket, so libzmq's I/O thread inherits the lower one:
// on a machine whose cores the jobs fill, answering requests takes the CPU the jobs leave
// rather than an equal share (docs/service.md, "Request priority").
struct RequestThreadPriority {
  explicit RequestThreadPriority(int nice) {
    if (nice <= 0) return;
    errno = 0;
    const int now = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
    if (errno == 0 && ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), std::min(now + nice, 19)) != 0) {
      std::cerr << "pileflowd: could not lower the request thread's priority: " << std::strerror(errno) << "\n";
    }
  }
};

class Loop {
 public:
  Loop(const DaemonConfig& config, zmq::context_t& context)
      : config_(config),
        store_(config.database),
        checkpoints_(config.database.string() + ".checkpoints"),
        job_files_(config.database.string() + ".files"),
        pool_(config.workers),
        request_priority_(config.request_nice),
        remote_(store_, checkpoints_, config.threads_per_job, std::chrono::duration<double>(config.worker_timeout_s)),
        router_(context, zmq::socket_type::router) {
    if (config.users) {
      zap_.emplace(context, zmq::socket_type::rep);
      zap_->bind(std::string(protocol::kZapEndpoint));  // before any client can connect
      router_.set(zmq::sockopt::curve_server, 1);
      router_.set(zmq::sockopt::curve_secretkey, config.server_keys->secret_key);
      router_.set(zmq::sockopt::zap_domain, std::string(protocol::kZapDomain));
    }
    router_.set(zmq::sockopt::linger, 0);
    router_.set(zmq::sockopt::maxmsgsize, kMaxRequestBytes);
    router_.bind(config.endpoint);
    set_up_remote_workers();
    // Bound and holding the store lock: whatever is still marked running was running
    // when a previous daemon died.
    std::vector<std::string> stale_slurm_jobs;
    for (auto id : store_.recover_after_crash()) {
      std::cerr << "pileflowd: job " << id << " was running when the daemon stopped; it resumes\n";
      if (slurm_) stale_slurm_jobs.push_back(slurm_job_of(id));
    }
    if (slurm_) slurm_->cancel_stale(stale_slurm_jobs);
    store_.fit_rows("");  // reads the succeeded jobs' fits once, so the first table is as fast as the rest
    store_.append_event(0, "daemon", "pileflowd listening on " + router_.get(zmq::sockopt::last_endpoint));
    std::cerr << "pileflowd: listening on " << router_.get(zmq::sockopt::last_endpoint) << ", store "
              << config.database.string() << " (schema " << store_.schema_version() << "), "
              << (slurm_ ? "Slurm executor" : std::to_string(config.workers) + " worker(s)") << ", " << (config.users ? "CURVE for " + std::to_string(config.users->size()) + " user(s)"
                                                 : std::string("no authentication (loopback only)"))
              << "\n";
  }

  void run(const std::atomic<bool>& stop) {
    auto next_tick = Clock::now();
    while (!stop) {
      auto now = Clock::now();
      if (now >= next_tick) {
        dispatch_jobs();
        remote_.check_heartbeats();
        if (slurm_) slurm_->follow();
        next_tick = now + protocol::kSchedulerTick;
      }
      std::vector<zmq::pollitem_t> items = {{router_.handle(), 0, ZMQ_POLLIN, 0}};
      if (zap_) items.push_back({zap_->handle(), 0, ZMQ_POLLIN, 0});
      const auto timeout = std::chrono::duration_cast<std::chrono::milliseconds>(next_tick - Clock::now());
      try {
        zmq::poll(items, std::max(timeout, std::chrono::milliseconds(0)));
      } catch (const zmq::error_t& e) {
        if (e.num() == EINTR) continue;  // a signal; the loop condition sees the flag
        throw;
      }
      if (items[0].revents & ZMQ_POLLIN) answer_request();
      if (zap_ && (items[1].revents & ZMQ_POLLIN)) answer_zap(*zap_, *config_.users);
    }
    shut_down();
  }

 private:
  // The scheduler's next queued job, started (queued -> running); for the local pool,
  // Slurm and pull workers alike.
  std::optional<proto::JobInfo> take_next() {
    const auto next = scheduler_.pick(store_.queued_by_owner());
    if (!next) return std::nullopt;
    auto job = store_.start(*next);
    if (job) scheduler_.served(job->owner());
    return job;
  }

  void dispatch_jobs() {
    try {
      if (slurm_) {
        while (slurm_->can_submit()) {
          auto job = take_next();
          if (!job) return;
          slurm_->submit(*job, store_);
        }
        return;
      }
      while (pool_.idle() > 0) {
        auto job = take_next();
        if (!job) return;
        const std::int64_t id = job->id();
        pool_.start(id, [this, job = std::move(*job)](const JobFlags& flags) {
          execute_job(store_, checkpoints_, job_files_, job, config_.threads_per_job, flags);
        });
      }
    } catch (const std::exception& e) {
      std::cerr << "pileflowd: cannot dispatch queued jobs: " << e.what() << "\n";
    }
  }

  // Pull workers take from the same queue; with --executor slurm every dispatched job
  // becomes a Slurm batch job whose worker connects back to this endpoint.
  void set_up_remote_workers() {
    remote_.set_take_next([this] { return take_next(); });
    if (config_.executor != "slurm") return;
    SlurmConfig slurm = config_.slurm;
    slurm.threads = config_.threads_per_job;
    if (slurm.worker_endpoint.empty()) slurm.worker_endpoint = router_.get(zmq::sockopt::last_endpoint);
    if (slurm.output_directory.empty()) slurm.output_directory = config_.database.string() + ".slurm";
    slurm_.emplace(std::move(slurm), remote_);
    remote_.set_release([this](const Lease& lease) { slurm_->cancel(lease); });
  }

  std::string slurm_job_of(std::int64_t id) {
    proto::JobInfo job;
    job.set_id(id);
    remote_.describe(job);
    return job.slurm_job_id();
  }

  void answer_request() {
    std::vector<zmq::message_t> frames;
    try {
      if (!zmq::recv_multipart(router_, std::back_inserter(frames), zmq::recv_flags::dontwait)) return;
    } catch (const zmq::error_t& e) {
      std::cerr << "pileflowd: dropped a request: " << e.what() << "\n";
      return;
    }
    if (frames.empty()) return;
    // REQ clients send [identity][empty][request]; a DEALER may leave out the empty frame.
    const bool delimited = frames.size() > 1 && frames[1].size() == 0;
    const std::size_t first_body = delimited ? 2 : 1;
    proto::Reply reply;
    if (frames.size() != first_body + 1) {
      reply.set_protocol_version(protocol::kVersion);
      reply.set_code(proto::BAD_REQUEST);
      reply.set_message("expected one request frame, got " + std::to_string(frames.size() - first_body));
    } else {
      Caller caller;
      if (config_.users) caller = authenticated_caller(frames[first_body]);
      HandlerContext context{store_, pool_, config_.users.has_value(), &job_files_, &remote_};
      reply = answer(context, frames[first_body].to_string(), caller);
    }
    std::vector<zmq::message_t> out;
    out.emplace_back(frames[0].data(), frames[0].size());
    if (delimited) out.emplace_back();
    std::string bytes;
    reply.SerializeToString(&bytes);
    out.emplace_back(bytes.data(), bytes.size());
    try {
      zmq::send_multipart(router_, out, zmq::send_flags::dontwait);
    } catch (const zmq::error_t& e) {
      std::cerr << "pileflowd: could not send a reply: " << e.what() << "\n";
    }
  }

  Caller authenticated_caller(zmq::message_t& message) const {
    try {
      const std::string name = message.gets("User-Id");
      const protocol::User* user = config_.users->find_by_name(name);
      return {name, user != nullptr && user->admin, user != nullptr && user->worker};
    } catch (const zmq::error_t&) {
      return {"", false, false};
    }
  }

  void shut_down() {
    std::cerr << "pileflowd: stopping; running jobs checkpoint and return to the queue\n";
    for (auto id : pool_.shut_down()) store_.requeue(id, "the daemon stopped before it began");
    remote_.shut_down();
    store_.append_event(0, "daemon", "pileflowd stopped cleanly");
  }

  const DaemonConfig& config_;
  Store store_;
  CheckpointFiles checkpoints_;
  JobFiles job_files_;
  WorkerPool pool_;
  RequestThreadPriority request_priority_;  // after pool_, before every socket
  FairShareScheduler scheduler_;
  RemoteJobs remote_;
  std::optional<SlurmExecutor> slurm_;
  zmq::socket_t router_;
  std::optional<zmq::socket_t> zap_;
};

}  // namespace

void check_endpoint_allowed(const std::string& endpoint, bool have_users) {
  if (have_users) return;
  static const std::regex loopback(R"(^(tcp://(127\.\d+\.\d+\.\d+|localhost|\[::1\]):(\d+|\*)|ipc://.+|inproc://.+)$)");
  if (!std::regex_match(endpoint, loopback)) {
    throw std::invalid_argument("refusing to bind " + endpoint +
                                " without authentication: bind a loopback address (tcp://127.0.0.1:PORT), or give "
                                "--users FILE and --server-key PREFIX to require CURVE keys");
  }
}

namespace {

// One daemon per store: a second one would requeue the first one's running jobs. The
// kernel drops the lock when the process ends, however it ends.
class StoreLock {
 public:
  explicit StoreLock(const std::filesystem::path& database) : path_(database.string() + ".lock") {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error("cannot open " + path_ + ": " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw std::runtime_error("another pileflowd is using the store " + database.string() + " (" + path_ +
                               " is locked); stop it first or give another --db");
    }
  }
  ~StoreLock() { ::close(fd_); }
  StoreLock(const StoreLock&) = delete;
  StoreLock& operator=(const StoreLock&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace

void serve(const DaemonConfig& config, const std::atomic<bool>& stop) {
  check_endpoint_allowed(config.endpoint, config.users.has_value());
  if (config.users && !config.server_keys) {
    throw std::invalid_argument("--users needs --server-key PREFIX (make one with `pileflow keygen --out PREFIX`)");
  }
  // 0: no local executor, only remote workers (pileflow worker --pull).
  if (config.workers < 0) throw std::invalid_argument("--workers must be 0 (remote workers only) or more");
  if (config.threads_per_job < 1) throw std::invalid_argument("--threads-per-job must be at least 1");
  if (config.request_nice < 0 || config.request_nice > 19) {
    throw std::invalid_argument("--request-nice must be 0 (the jobs' priority) to 19, not " +
                                std::to_string(config.request_nice));
  }
  if (config.executor != "local" && config.executor != "slurm") {
    throw std::invalid_argument("--executor " + config.executor + " is not known; allowed: local, slurm");
  }
  if (!(config.worker_timeout_s > 0)) {
    throw std::invalid_argument("--worker-timeout must be positive, not " + std::to_string(config.worker_timeout_s));
  }
  if (config.database.has_parent_path()) std::filesystem::create_directories(config.database.parent_path());
  const StoreLock lock(config.database);
  zmq::context_t context;
  Loop loop(config, context);
  loop.run(stop);
}

}  // namespace pileflow::server
