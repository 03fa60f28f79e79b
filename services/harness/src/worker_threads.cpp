#include "spikeservo/harness/worker_threads.hpp"

#include <stdexcept>

namespace spikeservo::harness {

void WorkerThreads::run(std::size_t worker, std::function<void()> job) {
  if (busy(worker)) throw std::logic_error("WorkerThreads::run: the worker is busy");
  jobs_[worker] = std::async(std::launch::async, [this, worker, job = std::move(job)] {
    Ended e{worker, nullptr};
    try {
      job();
    } catch (...) {
      e.error = std::current_exception();
    }
    {
      const std::lock_guard lock(mutex_);
      ended_.push_back(e);
    }
    ended_cv_.notify_one();
  });
}

std::size_t WorkerThreads::wait_any() {
  Ended e;
  {
    std::unique_lock lock(mutex_);
    ended_cv_.wait(lock, [&] { return !ended_.empty(); });
    e = ended_.front();
    ended_.pop_front();
  }
  jobs_[e.worker].get();  // the thread is done with its state
  if (e.error) {
    wait_all();
    std::rethrow_exception(e.error);
  }
  return e.worker;
}

void WorkerThreads::wait_all() {
  for (auto& j : jobs_) {
    if (j.valid()) j.wait();
  }
}

}  // namespace spikeservo::harness
