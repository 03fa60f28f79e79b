#pragma once
// A content filter (DDS content-filtered topic, filter class kThrottleFilterClass) that lets a
// reader ask for at most one sample per interval from each writer. Every spikeservo participant registers it, so
// the *writer* evaluates it for each such reader and never sends the samples it drops: a live
// viewer that wants 60 samples a second costs a 2 k steps/s lockstep 60 deliveries, not 2000.
// A participant that does not know the filter (another vendor's) sends everything, and the
// reader then filters on arrival.
//
// The expression is the interval in microseconds, as a decimal integer ("16666"). A State's first
// step and its terminal one always pass, so an observer sees every episode start and end.

#include <fastdds/dds/domain/DomainParticipant.hpp>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace spikeservo::dds {

inline constexpr const char* kThrottleFilterClass = "SPIKESERVO_THROTTLE";

// The filter expression for `min_interval` (> 0).
std::string throttle_expression(std::chrono::microseconds min_interval);
// The interval an expression names; nullopt unless it is a positive decimal integer of
// microseconds up to one hour.
std::optional<std::chrono::microseconds> parse_throttle_expression(std::string_view expression);

// The rule itself, free of DDS: pass the first sample, then one at least `min_interval` after the
// last passed, and always one that must pass (which restarts the interval).
class SampleThrottle {
 public:
  explicit SampleThrottle(std::chrono::nanoseconds min_interval) : min_interval_ns_(min_interval.count()) {}
  bool pass(std::chrono::steady_clock::time_point now, bool must_pass);

 private:
  std::int64_t min_interval_ns_;
  std::int64_t last_pass_ns_ = 0;
  bool passed_any_ = false;
};

// Registers the throttle's factory on `participant` (the factory is a process-wide singleton
// that outlives every participant). False, with a warning logged, when Fast DDS refuses.
bool register_throttle_filter(eprosima::fastdds::dds::DomainParticipant& participant);

}  // namespace spikeservo::dds
