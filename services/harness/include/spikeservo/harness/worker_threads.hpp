#pragma once
// One job at a time per worker, each on a thread of its own, and a wait for whichever ends
// first: how the in-process training and evaluation fly N closed loops at once. A job owns its
// worker's state while it runs; the caller touches that state again only after wait_any()
// returned the worker.

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <future>
#include <mutex>
#include <vector>

namespace spikeservo::harness {

class WorkerThreads {
 public:
  explicit WorkerThreads(std::size_t workers) : jobs_(workers) {}
  ~WorkerThreads() { wait_all(); }
  WorkerThreads(const WorkerThreads&) = delete;
  WorkerThreads& operator=(const WorkerThreads&) = delete;

  [[nodiscard]] std::size_t size() const { return jobs_.size(); }
  [[nodiscard]] bool busy(std::size_t worker) const { return jobs_[worker].valid(); }

  // Starts `job` for `worker`, which must be free.
  void run(std::size_t worker, std::function<void()> job);
  // Waits until a job ends and returns its worker, free again. A job that threw: the others are
  // waited for, then its exception is rethrown.
  std::size_t wait_any();
  void wait_all();

 private:
  struct Ended {
    std::size_t worker = 0;
    std::exception_ptr error;
  };
  std::vector<std::future<void>> jobs_;
  std::mutex mutex_;
  std::condition_variable ended_cv_;
  std::deque<Ended> ended_;  // guarded by mutex_
};

}  // namespace spikeservo::harness
