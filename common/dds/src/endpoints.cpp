#include "spikeservo/dds/endpoints.hpp"

#include "spikeservo/dds/throttle_filter.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

namespace spikeservo::dds {

using eprosima::fastrtps::types::ReturnCode_t;

namespace {
// Matching is rare and short: waiting for it polls every 2 ms what the match callbacks recorded.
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

void MatchedPeers::on_change(const fdds::InstanceHandle_t& remote, int change, int current_count) {
  eprosima::fastrtps::rtps::GUID_t guid;
  eprosima::fastrtps::rtps::iHandle2GUID(guid, remote);
  const std::string id = participant_id_of(guid.guidPrefix);
  const std::lock_guard lock(mutex_);
  count_ = current_count;
  if (change == 0) return;
  const int n = (endpoints_by_participant_[id] += change);
  if (n <= 0) endpoints_by_participant_.erase(id);
}

int MatchedPeers::count() const {
  const std::lock_guard lock(mutex_);
  return count_;
}

std::vector<std::string> MatchedPeers::participants() const {
  const std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  out.reserve(endpoints_by_participant_.size());
  for (const auto& [id, _] : endpoints_by_participant_) out.push_back(id);
  return out;
}

bool MatchedPeers::has(const std::string& participant) const {
  const std::lock_guard lock(mutex_);
  return endpoints_by_participant_.count(participant) > 0;
}

// Fast DDS resets the status's change after calling the listener; nothing else may read the
// status (get_*_matched_status would reset it too, racing the callback), so the matched count
// comes from here as well.
struct WriterBase::Listener final : fdds::DataWriterListener {
  void on_publication_matched(fdds::DataWriter* /*writer*/, const fdds::PublicationMatchedStatus& info) override {
    peers.on_change(info.last_subscription_handle, info.current_count_change, info.current_count);
  }
  MatchedPeers peers;
};

struct ReaderBase::Listener final : fdds::DataReaderListener {
  void on_subscription_matched(fdds::DataReader* /*reader*/, const fdds::SubscriptionMatchedStatus& info) override {
    peers.on_change(info.last_publication_handle, info.current_count_change, info.current_count);
  }
  MatchedPeers peers;
};

WriterBase::WriterBase(Participant& participant, const std::string& topic, fdds::TypeSupport type,
                       std::string_view qos_role)
    : participant_(participant), listener_(std::make_unique<Listener>()), topic_(topic) {
  fdds::Topic& t = participant.topic(topic, type);
  const std::string profile = std::string(qos_role) + "_writer";
  // The listener hears matches only: data and every other status stay with the WaitSets.
  writer_ = participant.publisher().create_datawriter_with_profile(&t, profile, listener_.get(),
                                                                    fdds::StatusMask::publication_matched());
  if (writer_ == nullptr) {
    throw std::runtime_error("cannot create DDS writer on " + topic + " with profile " + profile +
                             refusal_hint(participant, "publish"));
  }
}

WriterBase::~WriterBase() { participant_.publisher().delete_datawriter(writer_); }

int WriterBase::matched_count() const { return listener_->peers.count(); }

std::vector<std::string> WriterBase::matched_participants() const { return listener_->peers.participants(); }
bool WriterBase::matched_participant(const std::string& id) const { return listener_->peers.has(id); }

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
                       std::string_view qos_role, std::chrono::microseconds throttle)
    : participant_(participant), listener_(std::make_unique<Listener>()), topic_(topic) {
  fdds::Topic& t = participant.topic(topic, type);
  fdds::TopicDescription* description = &t;
  if (throttle.count() > 0) {
    // A name of its own per reader: the participant may hold several throttled readers of a topic.
    static std::atomic<unsigned> serial{0};
    // The participant's id too: Fast DDS signs a filter by its topic's name, class and expression,
    // and a reader takes the result of another reader's filter with the same signature. Two
    // viewers' throttles run at different phases, so a shared signature would pass almost nothing.
    const std::string name = topic + "_throttled_" + participant.id() + "_" + std::to_string(serial.fetch_add(1));
    filtered_ = participant.get().create_contentfilteredtopic(name, &t, throttle_expression(throttle), {},
                                                              kThrottleFilterClass);
    if (filtered_ == nullptr) throw std::runtime_error("cannot create the throttled view of DDS topic " + topic);
    description = filtered_;
  }
  const std::string profile = std::string(qos_role) + "_reader";
  reader_ = participant.subscriber().create_datareader_with_profile(description, profile, listener_.get(),
                                                                    fdds::StatusMask::subscription_matched());
  if (reader_ == nullptr) {
    if (filtered_ != nullptr) participant.get().delete_contentfilteredtopic(filtered_);
    throw std::runtime_error("cannot create DDS reader on " + topic + " with profile " + profile +
                             refusal_hint(participant, "subscribe to"));
  }
  reader_->get_statuscondition().set_enabled_statuses(fdds::StatusMask::data_available());
}

ReaderBase::~ReaderBase() {
  participant_.subscriber().delete_datareader(reader_);
  if (filtered_ != nullptr) participant_.get().delete_contentfilteredtopic(filtered_);
}

int ReaderBase::matched_count() const { return listener_->peers.count(); }

std::vector<std::string> ReaderBase::matched_participants() const { return listener_->peers.participants(); }
bool ReaderBase::matched_participant(const std::string& id) const { return listener_->peers.has(id); }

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
