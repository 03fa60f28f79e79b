#include "spikeservo/dds/topics.hpp"

#include <algorithm>

namespace spikeservo::dds {

bool TopicSpec::allows_reader_role(std::string_view role) const {
  return !role.empty() && std::find(reader_roles.begin(), reader_roles.end(), role) != reader_roles.end();
}

std::span<const TopicSpec> all_topics() {
  static const std::array<TopicSpec, 11> kAll{topics::kState.spec,         topics::kCommand.spec,
                                              topics::kFeatures.spec,      topics::kSnnTelemetry.spec,
                                              topics::kEpisodeRequest.spec, topics::kEpisodeStatus.spec,
                                              topics::kSourceSelect.spec,  topics::kSourceSwitch.spec,
                                              topics::kCameraImage.spec,
                                              topics::kSnnWeights.spec,    topics::kNodeStatus.spec};
  return kAll;
}

std::string topic_name(const TopicSpec& topic, std::string_view ns) {
  std::string name = "rt/";
  if (topic.scope == Scope::Worker && !ns.empty()) {
    name += ns;
    name += '/';
  }
  name += topic.name;
  return name;
}

}  // namespace spikeservo::dds
