#pragma once
// One owner for switching the command source at run time, for `spikeservo select` and the viewer
// alike: a SourceSelect goes out with a `requested_by` unique to its requester, and physics
// answers every selection it applies with a SourceSwitch that carries the same text and says at
// which episode and step it took effect.

#include "spikeservo/common/types.hpp"
#include "spikeservo/dds/endpoints.hpp"

#include <spikeservo/msg/SourceSelectPubSubTypes.h>
#include <spikeservo/msg/SourceSwitchPubSubTypes.h>

#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

namespace spikeservo::dds {

class ShutdownSignal;

class SourceSelector {
 public:
  SourceSelector(Participant& participant, std::string_view ns);

  // A requested_by no other requester uses: "<who>:pid <pid> <nonce> #<n>" (n counts this
  // process's, the random nonce tells a reused pid apart), at most 63 characters for a short `who`.
  [[nodiscard]] static std::string unique_tag(std::string_view who);
  // True once physics's selection reader and switch writer are both matched.
  bool wait_for_physics(std::chrono::milliseconds timeout) const;
  // Writes the selection; false when Fast DDS refused it.
  bool send(const SourceSelect& select);
  // Whether every matched reader (physics) acknowledged what was sent, within `timeout`.
  bool wait_delivered(std::chrono::milliseconds timeout) { return select_writer_.wait_for_acknowledgments(timeout); }
  // Waits for the SourceSwitch that answers `requested_by`; nullopt when `timeout` passed (or
  // `shutdown` was requested) first. Other requesters' answers are skipped.
  std::optional<SourceSwitch> wait_for_switch(std::string_view requested_by, std::chrono::milliseconds timeout,
                                              ShutdownSignal* shutdown = nullptr);

 private:
  // Every SourceSwitch that arrived since the last call, whoever asked.
  void take_switches(const std::function<void(const SourceSwitch&)>& on_switch);

  Writer<spikeservo::msg::SourceSelectPubSubType> select_writer_;
  Reader<spikeservo::msg::SourceSwitchPubSubType> switch_reader_;
};

}  // namespace spikeservo::dds
