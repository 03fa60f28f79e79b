#pragma once
// RAII DataWriter / DataReader with QoS from named XML profiles ("<role>_writer", "<role>_reader").

#include "spikeservo/dds/aligned_payload.hpp"
#include "spikeservo/dds/participant.hpp"
#include "spikeservo/dds/topics.hpp"

#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>

#include <algorithm>
#include <chrono>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace spikeservo::dds {

// What NodeStatus reports about an endpoint.
class EndpointInfo {
 public:
  virtual ~EndpointInfo() = default;
  [[nodiscard]] virtual const std::string& topic_name() const = 0;
  [[nodiscard]] virtual bool is_writer() const = 0;
  [[nodiscard]] virtual int matched_count() const = 0;
  // The participants (participant_id()) of the matched remote endpoints, each once, sorted.
  [[nodiscard]] virtual std::vector<std::string> matched_participants() const = 0;
  // Whether a matched remote endpoint belongs to participant `id`; without copying the list.
  [[nodiscard]] virtual bool matched_participant(const std::string& id) const {
    const auto all = matched_participants();
    return std::binary_search(all.begin(), all.end(), id);
  }
};

// Which remote endpoints one endpoint has matched, by participant, and how many: kept from Fast
// DDS's match callbacks (its 2.9 get_matched_subscriptions/publications are unsupported).
// Thread-safe: the callbacks come on Fast DDS's discovery threads.
class MatchedPeers {
 public:
  // A remote endpoint (its instance handle, i.e. GUID) matched (change +1) or unmatched (-1);
  // `current_count` is Fast DDS's count of matched endpoints after it.
  void on_change(const fdds::InstanceHandle_t& remote, int change, int current_count);
  [[nodiscard]] std::vector<std::string> participants() const;
  [[nodiscard]] bool has(const std::string& participant) const;
  [[nodiscard]] int count() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, int> endpoints_by_participant_;
  int count_ = 0;
};

class WriterBase : public EndpointInfo {
 public:
  WriterBase(Participant& participant, const std::string& topic, fdds::TypeSupport type, std::string_view qos_role);
  ~WriterBase() override;
  WriterBase(const WriterBase&) = delete;
  WriterBase& operator=(const WriterBase&) = delete;

  [[nodiscard]] const std::string& topic_name() const override { return topic_; }
  [[nodiscard]] bool is_writer() const override { return true; }
  [[nodiscard]] int matched_count() const override;
  [[nodiscard]] std::vector<std::string> matched_participants() const override;
  [[nodiscard]] bool matched_participant(const std::string& id) const override;
  // Blocks until at least `n` readers are matched or the timeout passes.
  bool wait_for_matched(int n, std::chrono::milliseconds timeout) const;
  // Blocks until every matched reliable reader acknowledged everything written so far.
  bool wait_for_acknowledgments(std::chrono::milliseconds timeout);
  [[nodiscard]] fdds::DataWriter& get() { return *writer_; }
  [[nodiscard]] Participant& participant() const { return participant_; }

 protected:
  bool write_raw(void* sample);

 private:
  struct Listener;
  Participant& participant_;
  std::unique_ptr<Listener> listener_;  // outlives writer_
  fdds::DataWriter* writer_ = nullptr;
  std::string topic_;
};

template <class PubSubType>
class Writer final : public WriterBase {
 public:
  using Msg = typename PubSubType::type;
  // A topic of the table (topics.hpp), in namespace `ns` if it is a worker topic.
  explicit Writer(Participant& participant, const Topic<PubSubType>& topic, std::string_view ns = {})
      : WriterBase(participant, dds::topic_name(topic.spec, ns), fdds::TypeSupport(new AlignedPayload<PubSubType>()), topic.spec.writer_role) {}
  // Any topic name and role: for the DDS layer's own tests and benchmarks.
  Writer(Participant& participant, const std::string& topic, std::string_view qos_role)
      : WriterBase(participant, topic, fdds::TypeSupport(new AlignedPayload<PubSubType>()), qos_role) {}
  // False when Fast DDS refused the sample (logged); never throws.
  bool write(const Msg& msg) { return write_raw(const_cast<Msg*>(&msg)); }
};

// `role`, or the topic's usual reader role when empty; std::logic_error when the table does not
// list it for the topic.
std::string_view checked_reader_role(const TopicSpec& topic, std::string_view role);

class ReaderBase : public EndpointInfo {
 public:
  // `throttle` > 0: at most one sample per that interval, dropped by the writers that know the
  // filter before they send (spikeservo/dds/throttle_filter.hpp); 0: every sample.
  ReaderBase(Participant& participant, const std::string& topic, fdds::TypeSupport type, std::string_view qos_role,
             std::chrono::microseconds throttle = {});
  ~ReaderBase() override;
  ReaderBase(const ReaderBase&) = delete;
  ReaderBase& operator=(const ReaderBase&) = delete;

  [[nodiscard]] const std::string& topic_name() const override { return topic_; }
  [[nodiscard]] bool is_writer() const override { return false; }
  [[nodiscard]] int matched_count() const override;
  [[nodiscard]] std::vector<std::string> matched_participants() const override;
  [[nodiscard]] bool matched_participant(const std::string& id) const override;
  bool wait_for_matched(int n, std::chrono::milliseconds timeout) const;
  // Triggers while unread data is available. Attach it to a WaitSet; after a wake-up, drain the
  // reader completely (DATA_AVAILABLE is cleared by any take, not by the last one).
  [[nodiscard]] fdds::StatusCondition& data_condition();
  [[nodiscard]] fdds::DataReader& get() { return *reader_; }

 protected:
  bool take_raw(void* sample);

 private:
  struct Listener;
  Participant& participant_;
  std::unique_ptr<Listener> listener_;  // outlives reader_
  fdds::ContentFilteredTopic* filtered_ = nullptr;  // when throttled
  fdds::DataReader* reader_ = nullptr;
  std::string topic_;
};

template <class PubSubType>
class Reader final : public ReaderBase {
 public:
  using Msg = typename PubSubType::type;
  // A topic of the table in namespace `ns` (worker topics), with one of the reader roles the
  // table lists for it (std::logic_error otherwise); empty = the table's usual one. `throttle`
  // as for ReaderBase.
  Reader(Participant& participant, const Topic<PubSubType>& topic, std::string_view ns = {},
         std::string_view qos_role = {}, std::chrono::microseconds throttle = {})
      : ReaderBase(participant, dds::topic_name(topic.spec, ns), fdds::TypeSupport(new AlignedPayload<PubSubType>()),
                   checked_reader_role(topic.spec, qos_role), throttle) {}
  // Any topic name and role: for the DDS layer's own tests and benchmarks.
  Reader(Participant& participant, const std::string& topic, std::string_view qos_role,
         std::chrono::microseconds throttle = {})
      : ReaderBase(participant, topic, fdds::TypeSupport(new AlignedPayload<PubSubType>()), qos_role, throttle) {}
  // Takes the next valid sample into `out`; false when none is left.
  bool take(Msg& out) { return take_raw(&out); }
};

// A match seen from one side: the remote endpoint learns of this one in the same discovery
// exchange, but on a loaded machine a moment later, and a volatile writer that has not matched a
// reader yet never sends it what it writes meanwhile. Returns true once no endpoint's matched
// count has changed for `settle`; false when `limit` passed first (logged as a warning: the run
// starts anyway) or `keep_waiting` (called about every 10 ms) said no. Run it after the wait for the endpoints a run needs and before the run's
// first request. A heuristic: the remote side's match cannot be seen from here, and one lost
// discovery message is repaired only at the next discovery heartbeat (1 s); a run that still
// misses samples must notice it (the learner re-runs the attempt, the evaluator stops).
bool wait_for_settled_matches(std::span<const EndpointInfo* const> endpoints, std::chrono::milliseconds settle,
                              std::chrono::milliseconds limit, const std::function<bool()>& keep_waiting);
inline bool wait_for_settled_matches(std::initializer_list<const EndpointInfo*> endpoints, std::chrono::milliseconds settle,
                                     std::chrono::milliseconds limit, const std::function<bool()>& keep_waiting) {
  return wait_for_settled_matches(std::span<const EndpointInfo* const>(endpoints.begin(), endpoints.size()), settle, limit,
                                  keep_waiting);
}
// Long enough for the other side of a discovery exchange on a loaded 2-core machine (it takes a
// few milliseconds when idle), short against a run's connect; and how long to wait at most.
inline constexpr std::chrono::milliseconds kMatchSettle{500};
inline constexpr std::chrono::seconds kMatchSettleLimit{5};

}  // namespace spikeservo::dds
