#pragma once
// The spikeservo nodes on the domain, as their NodeStatus reports them (latched, keyed by node
// name), and which DDS participant each one is. Readiness checks name the nodes they wait for
// through it instead of counting matches: a foreign endpoint on a topic adds to a count, but it is
// no node's participant (docs/architecture.md, "Readiness").

#include "spikeservo/common/types.hpp"
#include "spikeservo/dds/endpoints.hpp"

#include <spikeservo/msg/NodeStatusPubSubTypes.h>

#include <map>
#include <string>
#include <vector>

namespace spikeservo::dds {

class NodeDirectory {
 public:
  explicit NodeDirectory(Participant& participant);

  // Takes every NodeStatus received since the last call; returns whether any arrived.
  bool update();
  // Every node seen so far, by qualified name ("w1/expert"), with its newest report.
  [[nodiscard]] const std::map<std::string, NodeReport>& nodes() const { return nodes_; }
  // nullptr until `node` has reported.
  [[nodiscard]] const NodeReport* find(const std::string& node) const;
  // Whether `endpoint` (this process's) has matched an endpoint of a participant that reported as
  // `node`. Every participant that did counts, not only the newest: a second node of the name
  // reports once before it refuses to run (NodeStatusReporter::refuse_duplicate), and must not
  // hide the one that runs. One that has gone no longer matches. False while none reported.
  [[nodiscard]] bool matched(const EndpointInfo& endpoint, const std::string& node) const;
  // Triggers while a NodeStatus is unread (attach it to a WaitSet; update() drains it).
  [[nodiscard]] fdds::StatusCondition& data_condition() { return reader_.data_condition(); }

 private:
  Reader<spikeservo::msg::NodeStatusPubSubType> reader_;
  spikeservo::msg::NodeStatus msg_;
  std::map<std::string, NodeReport> nodes_;
  std::map<std::string, std::vector<std::string>> participants_;  // of each node name, as reported
};

}  // namespace spikeservo::dds
