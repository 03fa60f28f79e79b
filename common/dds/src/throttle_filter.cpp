#include "spikeservo/dds/throttle_filter.hpp"

#include <fastdds/dds/topic/IContentFilter.hpp>
#include <fastdds/dds/topic/IContentFilterFactory.hpp>
#include <spdlog/spdlog.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <charconv>
#include <mutex>

namespace spikeservo::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string throttle_expression(std::chrono::microseconds min_interval) { return std::to_string(min_interval.count()); }

std::optional<std::chrono::microseconds> parse_throttle_expression(std::string_view expression) {
  std::int64_t us = 0;
  const auto* end = expression.data() + expression.size();
  const auto [ptr, ec] = std::from_chars(expression.data(), end, us);
  if (expression.empty() || ec != std::errc() || ptr != end || us <= 0 || us > 3'600'000'000) return std::nullopt;
  return std::chrono::microseconds(us);
}

bool SampleThrottle::pass(std::chrono::steady_clock::time_point now, bool must_pass) {
  const std::int64_t t = std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count();
  if (!must_pass && passed_any_ && t - last_pass_ns_ < min_interval_ns_) return false;
  passed_any_ = true;
  last_pass_ns_ = t;
  return true;
}

namespace {

// Fast DDS's two interfaces have no virtual destructor; these classes are final and deleted only
// as themselves.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnon-virtual-dtor"

// One per reader and writer pair on the writer's side (Fast DDS creates one for each matched
// reader that names the class), one per reader on its own side. evaluate() is const by Fast DDS's
// interface yet must remember the last pass; the mutex covers a reader's instance, which more
// than one receive thread may call.
class ThrottleFilter final : public fdds::IContentFilter {
 public:
  ThrottleFilter(std::chrono::microseconds interval, const fdds::TopicDataType* state_type)
      : throttle_(interval), state_type_(state_type) {}

  void set_interval(std::chrono::microseconds interval) {
    const std::lock_guard lock(mutex_);
    throttle_ = SampleThrottle(interval);
  }

  bool evaluate(const SerializedPayload& payload, const FilterSampleInfo& /*sample_info*/,
                const GUID_t& /*reader_guid*/) const override {
    const std::lock_guard lock(mutex_);
    return throttle_.pass(std::chrono::steady_clock::now(), must_pass(payload));
  }

 private:
  // A State that starts or ends an episode. Fast DDS's deserialize() takes a non-const payload
  // but only reads it.
  bool must_pass(const SerializedPayload& payload) const {
    if (state_type_ == nullptr) return false;
    auto* p = const_cast<SerializedPayload*>(&payload);  // NOLINT(cppcoreguidelines-pro-type-const-cast)
    if (!const_cast<fdds::TopicDataType*>(state_type_)->deserialize(p, &state_)) return true;  // pass what we cannot read
    return state_.step() == 0 || state_.terminal();
  }

  mutable std::mutex mutex_;
  mutable SampleThrottle throttle_;
  const fdds::TopicDataType* state_type_;  // non-null for State topics
  mutable spikeservo::msg::State state_;   // decode scratch, reused: no allocation per sample
};

class ThrottleFilterFactory final : public fdds::IContentFilterFactory {
 public:
  ReturnCode_t create_content_filter(const char* /*filter_class_name*/, const char* type_name,
                                     const fdds::TopicDataType* data_type, const char* filter_expression,
                                     const ParameterSeq& filter_parameters,
                                     fdds::IContentFilter*& filter_instance) override {
    if (filter_parameters.length() != 0) return ReturnCode_t::RETCODE_BAD_PARAMETER;
    if (filter_expression == nullptr) {  // new parameters for an existing filter: it takes none
      return filter_instance != nullptr ? ReturnCode_t::RETCODE_OK : ReturnCode_t::RETCODE_BAD_PARAMETER;
    }
    const auto interval = parse_throttle_expression(filter_expression);
    if (!interval) return ReturnCode_t::RETCODE_BAD_PARAMETER;
    if (filter_instance != nullptr) {
      static_cast<ThrottleFilter*>(filter_instance)->set_interval(*interval);
      return ReturnCode_t::RETCODE_OK;
    }
    const bool is_state = type_name != nullptr && state_type_name_ == type_name;
    filter_instance = new ThrottleFilter(*interval, is_state ? data_type : nullptr);
    return ReturnCode_t::RETCODE_OK;
  }

  ReturnCode_t delete_content_filter(const char* /*filter_class_name*/, fdds::IContentFilter* filter_instance) override {
    delete static_cast<ThrottleFilter*>(filter_instance);
    return ReturnCode_t::RETCODE_OK;
  }

 private:
  const std::string state_type_name_ = spikeservo::msg::StatePubSubType().getName();
};

#pragma GCC diagnostic pop

}  // namespace

bool register_throttle_filter(fdds::DomainParticipant& participant) {
  // Never destroyed: a participant that outlives static destruction still finds it.
  static auto* const factory = new ThrottleFilterFactory();
  if (participant.lookup_content_filter_factory(kThrottleFilterClass) != nullptr) return true;
  if (participant.register_content_filter_factory(kThrottleFilterClass, factory) == ReturnCode_t::RETCODE_OK) return true;
  spdlog::warn("DDS: cannot register the {} content filter: throttled readers get every sample", kThrottleFilterClass);
  return false;
}

}  // namespace spikeservo::dds
