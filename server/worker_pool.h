#pragma once
// A fixed pool of worker threads. The poll loop hands a job to an idle worker; each job
// carries a cancel flag (cancel ID) and all share an interrupt flag (shutdown).
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace pileflow::server {

struct JobFlags {
  std::atomic<bool> cancel{false};
  const std::atomic<bool>* interrupt = nullptr;
};

class WorkerPool {
 public:
  using Task = std::function<void(const JobFlags&)>;

  explicit WorkerPool(int workers);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Workers neither running nor about to run a job.
  int idle() const;
  void start(std::int64_t job_id, Task task);
  // False when the job is not (or no longer) on a worker.
  bool cancel(std::int64_t job_id);
  // Asks every running job to checkpoint and stop, waits for them, stops the threads.
  // Returns the jobs that were handed over but never began.
  std::vector<std::int64_t> shut_down();

 private:
  void work();

  struct Assignment {
    std::int64_t job_id;
    Task task;
  };
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Assignment> pending_;
  std::map<std::int64_t, std::shared_ptr<JobFlags>> active_;
  std::atomic<bool> interrupt_{false};
  bool stopping_ = false;
  int busy_ = 0;
  int workers_;
  std::vector<std::jthread> threads_;
};

}  // namespace pileflow::server
