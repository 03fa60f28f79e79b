#include "spikeservo/dds/node_directory.hpp"

#include "spikeservo/msgs/adapters.hpp"

#include <algorithm>

namespace spikeservo::dds {

NodeDirectory::NodeDirectory(Participant& participant) : reader_(participant, topics::kNodeStatus) {}

bool NodeDirectory::update() {
  bool any = false;
  while (reader_.take(msg_)) {
    NodeReport r = msgs::from_msg(msg_);
    auto& ids = participants_[r.node];
    if (!r.participant.empty() && std::find(ids.begin(), ids.end(), r.participant) == ids.end()) {
      ids.push_back(r.participant);
    }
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
  const auto it = participants_.find(node);
  if (it == participants_.end()) return false;
  return std::any_of(it->second.begin(), it->second.end(),
                     [&](const std::string& id) { return endpoint.matched_participant(id); });
}

}  // namespace spikeservo::dds
