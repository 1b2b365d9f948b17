#include "server/worker_pool.h"

#include <pthread.h>

namespace pileflow::server {

WorkerPool::WorkerPool(int workers) : workers_(workers) {
  threads_.reserve(static_cast<std::size_t>(workers));
  for (int i = 0; i < workers; ++i) threads_.emplace_back([this] { work(); });
}

WorkerPool::~WorkerPool() { shut_down(); }

int WorkerPool::idle() const {
  std::lock_guard lock(mutex_);
  return workers_ - busy_ - static_cast<int>(pending_.size());
}

void WorkerPool::start(std::int64_t job_id, Task task) {
  {
    std::lock_guard lock(mutex_);
    auto flags = std::make_shared<JobFlags>();
    flags->interrupt = &interrupt_;
    active_[job_id] = std::move(flags);
    pending_.push_back({job_id, std::move(task)});
  }
  wake_.notify_one();
}

bool WorkerPool::cancel(std::int64_t job_id) {
  std::lock_guard lock(mutex_);
  const auto it = active_.find(job_id);
  if (it == active_.end()) return false;
  it->second->cancel = true;
  return true;
}

std::vector<std::int64_t> WorkerPool::shut_down() {
  interrupt_ = true;
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  for (auto& thread : threads_) {
    if (thread.joinable()) thread.join();
  }
  threads_.clear();
  std::lock_guard lock(mutex_);
  std::vector<std::int64_t> unstarted;
  for (const auto& assignment : pending_) unstarted.push_back(assignment.job_id);
  pending_.clear();
  return unstarted;
}

void WorkerPool::work() {
  // Named for `top -H` and ps, and for the test that these threads keep the jobs' priority.
  ::pthread_setname_np(::pthread_self(), "pileflow-job");
  for (;;) {
    Assignment assignment;
    std::shared_ptr<JobFlags> flags;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !pending_.empty(); });
      // Jobs handed over but not begun are returned by shut_down() to be requeued.
      if (stopping_) return;
      assignment = std::move(pending_.front());
      pending_.pop_front();
      flags = active_.at(assignment.job_id);
      ++busy_;
    }
    assignment.task(*flags);
    {
      std::lock_guard lock(mutex_);
      active_.erase(assignment.job_id);
      --busy_;
    }
  }
}

}  // namespace pileflow::server
