#pragma once
// Publishes the node's NodeStatus (latched, keyed by node name): liveness, state and how many
// peers each endpoint matched. `spikeservo status` and deploy/up.sh read it.

#include "spikeservo/dds/endpoints.hpp"

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace spikeservo::dds {

enum class NodeState : std::uint8_t { Starting = 0, Idle = 1, Running = 2, Stopping = 3 };

class NodeStatusReporter {
 public:
  static constexpr std::chrono::milliseconds kPeriod{250};

  NodeStatusReporter(Participant& participant, std::string node);
  ~NodeStatusReporter();
  NodeStatusReporter(const NodeStatusReporter&) = delete;
  NodeStatusReporter& operator=(const NodeStatusReporter&) = delete;

  void track(const EndpointInfo& endpoint);
  void set_state(NodeState state);
  void set_progress(std::uint32_t episode_id, std::uint32_t step);
  void set_detail(std::string detail);
  // Publishes when the period has passed or the state changed since the last sample. Cheap
  // otherwise (one clock read), so loops may call it every iteration.
  void publish_if_due();
  void publish_now();

  // Two services of one kind in one namespace would both answer the same topics. Publishes this
  // node's status, listens until the node-status matches are still for `settle` (at most
  // `limit`), and throws std::runtime_error naming the other one when a live node of the same
  // name (another pid or host) reports. Of two started together, the younger one stops.
  void refuse_duplicate(std::chrono::milliseconds settle = std::chrono::milliseconds(300),
                        std::chrono::milliseconds limit = std::chrono::milliseconds(3000));

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spikeservo::dds
