#include "spikeservo/dds/endpoints.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <spdlog/spdlog.h>

#include <stdexcept>
#include <thread>
#include <vector>

namespace spikeservo::dds {

using eprosima::fastrtps::types::ReturnCode_t;

namespace {
// Matching is rare and short; a 2 ms poll keeps the code free of listener threads.
template <class F>
bool poll_until(std::chrono::milliseconds timeout, F&& done) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

// Under DDS-Security a missing grant is the usual reason an endpoint cannot be created.
std::string refusal_hint(const Participant& participant, const char* action) {
  if (participant.security_identity().empty()) return {};
  return " (DDS-Security: the permissions of identity '" + participant.security_identity() + "' may not allow it to " +
         action + " this topic)";
}
}  // namespace

WriterBase::WriterBase(Participant& participant, const std::string& topic, fdds::TypeSupport type,
                       std::string_view qos_role)
    : participant_(participant), topic_(topic) {
  fdds::Topic& t = participant.topic(topic, type);
  const std::string profile = std::string(qos_role) + "_writer";
  writer_ = participant.publisher().create_datawriter_with_profile(&t, profile);
  if (writer_ == nullptr) {
    throw std::runtime_error("cannot create DDS writer on " + topic + " with profile " + profile +
                             refusal_hint(participant, "publish"));
  }
}

WriterBase::~WriterBase() { participant_.publisher().delete_datawriter(writer_); }

int WriterBase::matched_count() const {
  fdds::PublicationMatchedStatus status;
  writer_->get_publication_matched_status(status);
  return status.current_count;
}

bool WriterBase::wait_for_matched(int n, std::chrono::milliseconds timeout) const {
  return poll_until(timeout, [&] { return matched_count() >= n; });
}

bool WriterBase::wait_for_acknowledgments(std::chrono::milliseconds timeout) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout).count();
  const eprosima::fastrtps::Duration_t d(static_cast<int32_t>(ns / 1'000'000'000),
                                         static_cast<uint32_t>(ns % 1'000'000'000));
  return writer_->wait_for_acknowledgments(d) == ReturnCode_t::RETCODE_OK;
}

bool WriterBase::write_raw(void* sample) {
  if (writer_->write(sample)) return true;
  spdlog::warn("DDS write on {} failed", topic_);
  return false;
}

std::string_view checked_reader_role(const TopicSpec& topic, std::string_view role) {
  if (role.empty()) return topic.reader_roles.front();
  if (!topic.allows_reader_role(role)) {
    throw std::logic_error("topic " + std::string(topic.name) + " has no reader role '" + std::string(role) +
                           "' (spikeservo/dds/topics.hpp)");
  }
  return role;
}

ReaderBase::ReaderBase(Participant& participant, const std::string& topic, fdds::TypeSupport type,
                       std::string_view qos_role)
    : participant_(participant), topic_(topic) {
  fdds::Topic& t = participant.topic(topic, type);
  const std::string profile = std::string(qos_role) + "_reader";
  reader_ = participant.subscriber().create_datareader_with_profile(&t, profile);
  if (reader_ == nullptr) {
    throw std::runtime_error("cannot create DDS reader on " + topic + " with profile " + profile +
                             refusal_hint(participant, "subscribe to"));
  }
  reader_->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
}

ReaderBase::~ReaderBase() { participant_.subscriber().delete_datareader(reader_); }

int ReaderBase::matched_count() const {
  fdds::SubscriptionMatchedStatus status;
  reader_->get_subscription_matched_status(status);
  return status.current_count;
}

bool ReaderBase::wait_for_matched(int n, std::chrono::milliseconds timeout) const {
  return poll_until(timeout, [&] { return matched_count() >= n; });
}

fdds::StatusCondition& ReaderBase::data_condition() { return reader_->get_statuscondition(); }

bool ReaderBase::take_raw(void* sample) {
  fdds::SampleInfo info;
  while (reader_->take_next_sample(sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (info.valid_data) return true;  // skip dispose/unregister notifications
  }
  return false;
}

bool wait_for_settled_matches(std::span<const EndpointInfo* const> endpoints, std::chrono::milliseconds settle,
                              std::chrono::milliseconds limit, const std::function<bool()>& keep_waiting) {
  auto counts = [&] {
    std::vector<int> c;
    c.reserve(endpoints.size());
    for (const EndpointInfo* e : endpoints) c.push_back(e->matched_count());
    return c;
  };
  const auto give_up = std::chrono::steady_clock::now() + limit;
  auto last = counts();
  auto still_since = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - still_since < settle) {
    if (!keep_waiting()) return false;
    if (std::chrono::steady_clock::now() >= give_up) {
      spdlog::warn("DDS matches still changing after {} ms; starting anyway", limit.count());
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (auto now = counts(); now != last) {
      last = std::move(now);
      still_since = std::chrono::steady_clock::now();
    }
  }
  return true;
}

}  // namespace spikeservo::dds
