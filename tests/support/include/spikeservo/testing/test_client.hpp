#pragma once
// A multi-process test's own DDS participant: it sees every State and Features sample, can act
// as the EXTERNAL command source, request episodes, select sources, and publish hostile input.
// It also reads NodeStatus to know when the services have matched it.

#include "spikeservo/common/types.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"

#include <gtest/gtest.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/NodeStatusPubSubTypes.h>
#include <spikeservo/msg/SnnTelemetryPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <chrono>
#include <cstring>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace spikeservo::testing {

using namespace std::chrono_literals;
namespace wire = spikeservo::msg;

class TestClient {
 public:
  // How long a wait lasts by default: longer than ServiceSet::cli's 30 s, because discovery and the
  // first samples can take seconds when the suite shares the machine's two cores.
  static constexpr std::chrono::seconds kPatience{40};

  explicit TestClient(int domain, const std::string& ns = {})
      : ns_(ns),
        participant_(options(domain)),
        states_(participant_, dds::topics::kState, ns, dds::qos::kStream),
        status_(participant_, dds::topics::kEpisodeStatus, ns, dds::qos::kEvents),
        nodes_(participant_, dds::topics::kNodeStatus),
        commands_(participant_, dds::topics::kCommand, ns),
        requests_(participant_, dds::topics::kEpisodeRequest, ns),
        selects_(participant_, dds::topics::kSourceSelect, ns),
        features_(participant_, dds::topics::kFeatures, ns, dds::qos::kStream),
        state_writer_(participant_, dds::topics::kState, ns),
        telemetry_(participant_, dds::topics::kSnnTelemetry, ns, dds::qos::kStream),
        weights_writer_(participant_, dds::topics::kSnnWeights) {
    ws_.attach(states_.data_condition());
    features_ws_.attach(features_.data_condition());
  }

  // Every SnnTelemetry sample received so far (non-blocking).
  std::vector<SnnTelemetrySample> take_telemetry() {
    std::vector<SnnTelemetrySample> out;
    wire::SnnTelemetry m;
    while (telemetry_.take(m)) out.push_back(msgs::from_msg(m));
    return out;
  }
  // Publishes weights as the learner would (hostile-input tests send corrupt ones).
  bool publish_weights(const SnnWeightsUpdate& w, int readers = 1) {
    if (!weights_writer_.wait_for_matched(readers, kPatience)) return false;
    weights_writer_.write(msgs::to_msg(w));
    return weights_writer_.wait_for_acknowledgments(5000ms);
  }

  // Waits until `node` (of this client's namespace) reports that its endpoint on `topic` matched
  // at least `n` peers, so samples published from now on reach this client (matching is not
  // symmetric in time).
  template <class PubSubType>
  bool node_matched(const std::string& node, const dds::Topic<PubSubType>& topic, bool writer, std::uint32_t n,
                    std::chrono::seconds timeout = kPatience) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    const std::string key =
        qualified_node_name(ns_, node) + "|" + dds::topic_name(topic.spec, ns_) + (writer ? "|w" : "|r");
    while (std::chrono::steady_clock::now() < deadline) {
      wire::NodeStatus m;
      while (nodes_.take(m)) {
        for (const auto& e : m.endpoints()) {
          endpoints_[m.node().to_string() + "|" + e.topic().to_string() + (e.is_writer() ? "|w" : "|r")] = e.matched();
        }
      }
      if (endpoints_[key] >= n) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }
  template <class PubSubType>
  bool physics_matched(const dds::Topic<PubSubType>& topic, bool writer, std::uint32_t n, std::chrono::seconds timeout = kPatience) {
    return node_matched("physics", topic, writer, n, timeout);
  }

  // The test's own writers must have matched physics too before it relies on them.
  bool writers_matched(std::chrono::seconds timeout = kPatience) {
    const auto t = std::chrono::duration_cast<std::chrono::milliseconds>(timeout);
    return commands_.wait_for_matched(1, t) && requests_.wait_for_matched(1, t) && selects_.wait_for_matched(1, t) &&
           states_.wait_for_matched(1, t);
  }

  // Next State, waiting up to `timeout`. The default outlasts ServiceSet::cli's 30 s connect wait,
  // so a loop started next to a CLI episode still sees its first State on a loaded machine.
  std::optional<VehicleState> next_state(std::chrono::milliseconds timeout = kPatience) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (states_.take(state_msg_)) return msgs::from_msg(state_msg_);
      if (!ws_.wait_until(deadline) && std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    }
  }

  // Next Features sample, waiting up to `timeout`.
  std::optional<FeatureVector> next_features(std::chrono::milliseconds timeout = kPatience) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    wire::Features m;
    for (;;) {
      if (features_.take(m)) return msgs::from_msg(m);
      if (!features_ws_.wait_until(deadline) && std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    }
  }
  // Publishes a State as if it came from physics (hostile-input tests).
  void publish_state(const VehicleState& s) { state_writer_.write(msgs::to_msg(s)); }
  bool state_writer_matched(int n, std::chrono::milliseconds t = kPatience) { return state_writer_.wait_for_matched(n, t); }

  std::optional<EpisodeStatus> finished(std::uint32_t episode_id, std::chrono::seconds timeout = 30s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      wire::EpisodeStatus m;
      while (status_.take(m)) {
        auto s = msgs::from_msg(m);
        if (s && s->episode_id == episode_id && s->event == EpisodeEvent::Finished) return s;
      }
      std::this_thread::sleep_for(10ms);
    }
    return std::nullopt;
  }

  void command(const VelocityCommand& c) { commands_.write(msgs::to_msg(c)); }
  bool select(const SourceSelect& s) {
    selects_.write(msgs::to_msg(s));
    return selects_.wait_for_acknowledgments(5000ms);
  }
  bool request(const EpisodeRequest& r) {
    requests_.write(msgs::to_msg(r));
    return requests_.wait_for_acknowledgments(5000ms);
  }

 private:
  static dds::ParticipantOptions options(int domain) {
    dds::ParticipantOptions o;
    o.domain_id = domain;
    o.name = "spikeservo/test";
    return o;
  }
  std::string ns_;
  dds::Participant participant_;
  dds::Reader<wire::StatePubSubType> states_;
  dds::Reader<wire::EpisodeStatusPubSubType> status_;
  dds::Reader<wire::NodeStatusPubSubType> nodes_;
  dds::Writer<wire::CommandPubSubType> commands_;
  dds::Writer<wire::EpisodeRequestPubSubType> requests_;
  dds::Writer<wire::SourceSelectPubSubType> selects_;
  dds::Reader<wire::FeaturesPubSubType> features_;
  dds::Writer<wire::StatePubSubType> state_writer_;
  dds::Reader<wire::SnnTelemetryPubSubType> telemetry_;
  dds::Writer<wire::SnnWeightsPubSubType> weights_writer_;
  dds::WaitSet ws_;
  dds::WaitSet features_ws_;
  wire::State state_msg_;
  std::map<std::string, std::uint32_t> endpoints_;
};


inline bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }


// Every field of State, compared bit for bit.
inline void expect_bit_identical(const VehicleState& dds, const VehicleState& ref) {
  const std::uint32_t k = dds.step;
  ASSERT_EQ(dds.episode_id, ref.episode_id);
  ASSERT_EQ(dds.step, ref.step);
  ASSERT_EQ(dds.episode.seed, ref.episode.seed) << "step " << k;
  ASSERT_EQ(dds.episode.num_steps, ref.episode.num_steps) << "step " << k;
  ASSERT_EQ(dds.episode.snn_weights_version, ref.episode.snn_weights_version) << "step " << k;
  ASSERT_EQ(dds.terminal, ref.terminal) << "step " << k;
  ASSERT_EQ(dds.crashed, ref.crashed) << "step " << k;
  ASSERT_EQ(dds.out_of_bounds, ref.out_of_bounds) << "step " << k;
  ASSERT_EQ(dds.missed_deadlines, ref.missed_deadlines) << "step " << k;
  ASSERT_EQ(dds.rejected_commands, ref.rejected_commands) << "step " << k;
  ASSERT_TRUE(same_bits(dds.applied_yaw_rate_radps, ref.applied_yaw_rate_radps)) << "step " << k;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(same_bits(dds.body.p_W[i], ref.body.p_W[i])) << "p_W step " << k;
    ASSERT_TRUE(same_bits(dds.body.v_W[i], ref.body.v_W[i])) << "v_W step " << k;
    ASSERT_TRUE(same_bits(dds.body.omega_B[i], ref.body.omega_B[i])) << "omega_B step " << k;
    ASSERT_TRUE(same_bits(dds.applied_v_W[i], ref.applied_v_W[i])) << "applied_v_W step " << k;
  }
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(same_bits(dds.body.q_WB.coeffs()[i], ref.body.q_WB.coeffs()[i])) << "q_WB step " << k;
    ASSERT_TRUE(same_bits(dds.motor_pwm[static_cast<std::size_t>(i)], ref.motor_pwm[static_cast<std::size_t>(i)]))
        << "motor_pwm step " << k;
    ASSERT_TRUE(same_bits(dds.rotor_speed_radps[static_cast<std::size_t>(i)],
                          ref.rotor_speed_radps[static_cast<std::size_t>(i)]))
        << "rotor speed step " << k;
  }
  ASSERT_TRUE(same_bits(dds.sim_time_s, ref.sim_time_s)) << "step " << k;
  ASSERT_EQ(dds.active_source, ref.active_source) << "step " << k;
  ASSERT_EQ(dds.applied_source, ref.applied_source) << "step " << k;
  ASSERT_EQ(dds.watchdog_active, ref.watchdog_active) << "step " << k;
}

}  // namespace spikeservo::testing
