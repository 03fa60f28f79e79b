#include "spikeservo/dds/node_directory.hpp"

#include "spikeservo/msgs/adapters.hpp"

namespace spikeservo::dds {

NodeDirectory::NodeDirectory(Participant& participant) : reader_(participant, topics::kNodeStatus) {}

bool NodeDirectory::update() {
  bool any = false;
  while (reader_.take(msg_)) {
    NodeReport r = msgs::from_msg(msg_);
    std::string name = r.node;
    nodes_.insert_or_assign(std::move(name), std::move(r));
    any = true;
  }
  return any;
}

const NodeReport* NodeDirectory::find(const std::string& node) const {
  const auto it = nodes_.find(node);
  return it == nodes_.end() ? nullptr : &it->second;
}

bool NodeDirectory::matched(const EndpointInfo& endpoint, const std::string& node) const {
  const NodeReport* n = find(node);
  if (n == nullptr || n->participant.empty()) return false;
  return endpoint.matched_participant(n->participant);
}

}  // namespace spikeservo::dds
