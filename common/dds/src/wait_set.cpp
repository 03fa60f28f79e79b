#include "spikeservo/dds/wait_set.hpp"

#include <fastrtps/types/TypesBase.h>

#include <stdexcept>

namespace spikeservo::dds {

using eprosima::fastrtps::types::ReturnCode_t;

WaitSet::~WaitSet() {
  for (auto* c : attached_) wait_set_.detach_condition(*c);
}

WaitSet& WaitSet::attach(fdds::Condition& condition) {
  if (wait_set_.attach_condition(condition) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot attach condition to WaitSet");
  }
  attached_.push_back(&condition);
  active_.reserve(attached_.size());
  return *this;
}

bool WaitSet::wait(std::chrono::nanoseconds timeout) {
  if (timeout < std::chrono::nanoseconds::zero()) timeout = std::chrono::nanoseconds::zero();
  const auto ns = timeout.count();
  const eprosima::fastrtps::Duration_t d(static_cast<int32_t>(ns / 1'000'000'000),
                                         static_cast<uint32_t>(ns % 1'000'000'000));
  active_.clear();
  return wait_set_.wait(active_, d) == ReturnCode_t::RETCODE_OK && !active_.empty();
}

bool WaitSet::wait_until(std::chrono::steady_clock::time_point deadline) {
  return wait(deadline - std::chrono::steady_clock::now());
}

}  // namespace spikeservo::dds
