#pragma once
// SIGINT/SIGTERM handling that is safe with DDS threads.
//
// The constructor blocks both signals in the calling thread; every thread created afterwards
// (including Fast DDS's) inherits the mask, so only a dedicated sigwait() thread ever sees them.
// That thread triggers a GuardCondition: service loops waiting in a WaitSet wake up, return,
// and their destructors delete the participant, which releases the /dev/shm segments.
// Construct it first in main(), before any participant. A second signal exits at once.

#include <fastdds/dds/core/condition/GuardCondition.hpp>

#include <atomic>
#include <thread>

namespace spikeservo::dds {

class ShutdownSignal {
 public:
  ShutdownSignal();
  ~ShutdownSignal();
  ShutdownSignal(const ShutdownSignal&) = delete;
  ShutdownSignal& operator=(const ShutdownSignal&) = delete;

  [[nodiscard]] eprosima::fastdds::dds::GuardCondition& guard() { return guard_; }
  [[nodiscard]] bool requested() const { return signal_.load() != 0; }
  [[nodiscard]] int signal_number() const { return signal_.load(); }
  // Programmatic shutdown (tests, fatal errors in another thread).
  void request(int signal_number = -1);

 private:
  void run();
  eprosima::fastdds::dds::GuardCondition guard_;
  std::atomic<int> signal_{0};
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

}  // namespace spikeservo::dds
