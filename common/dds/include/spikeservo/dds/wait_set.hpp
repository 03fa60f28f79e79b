#pragma once

#include <fastdds/dds/core/condition/Condition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>

#include <chrono>

namespace spikeservo::dds {

namespace fdds = eprosima::fastdds::dds;

// A Fast DDS WaitSet with std::chrono timeouts. Service loops block here, never in sleeps.
class WaitSet {
 public:
  WaitSet() = default;
  WaitSet(const WaitSet&) = delete;
  WaitSet& operator=(const WaitSet&) = delete;
  ~WaitSet();

  WaitSet& attach(fdds::Condition& condition);
  // True when an attached condition triggered, false when `timeout` passed first.
  bool wait(std::chrono::nanoseconds timeout);
  bool wait_until(std::chrono::steady_clock::time_point deadline);

 private:
  fdds::WaitSet wait_set_;
  fdds::ConditionSeq active_;  // reused between waits: no allocation per wait
  fdds::ConditionSeq attached_;
};

}  // namespace spikeservo::dds
