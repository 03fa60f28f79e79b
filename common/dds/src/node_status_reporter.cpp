#include "spikeservo/dds/node_status_reporter.hpp"

#include "spikeservo/dds/topics.hpp"

#include <spikeservo/msg/NodeStatusPubSubTypes.h>
#include <unistd.h>

#include <array>

namespace spikeservo::dds {

struct NodeStatusReporter::Impl {
  Impl(Participant& p, std::string node_name)
      : writer(p, std::string(topics::kNodeStatus), qos::kLatched), started(std::chrono::steady_clock::now()) {
    msg.node(std::move(node_name));
    msg.pid(static_cast<std::uint32_t>(getpid()));
    std::array<char, 64> host{};
    gethostname(host.data(), host.size() - 1);
    msg.host(host.data());
    msg.state(static_cast<std::uint8_t>(NodeState::Starting));
  }
  Writer<spikeservo::msg::NodeStatusPubSubType> writer;
  spikeservo::msg::NodeStatus msg;
  std::vector<const EndpointInfo*> endpoints;
  std::chrono::steady_clock::time_point started;
  std::chrono::steady_clock::time_point last_publish{};
  bool dirty = true;
};

NodeStatusReporter::NodeStatusReporter(Participant& participant, std::string node)
    : impl_(std::make_unique<Impl>(participant, std::move(node))) {}

NodeStatusReporter::~NodeStatusReporter() = default;

void NodeStatusReporter::track(const EndpointInfo& endpoint) {
  impl_->endpoints.push_back(&endpoint);
  impl_->dirty = true;
}

void NodeStatusReporter::set_state(NodeState state) {
  if (impl_->msg.state() != static_cast<std::uint8_t>(state)) {
    impl_->msg.state(static_cast<std::uint8_t>(state));
    impl_->dirty = true;
  }
}

void NodeStatusReporter::set_progress(std::uint32_t episode_id, std::uint32_t step) {
  impl_->msg.episode_id(episode_id);
  impl_->msg.step(step);
}

void NodeStatusReporter::set_detail(std::string detail) {
  if (detail.size() > 255) detail.resize(255);
  impl_->msg.detail(std::move(detail));
}

void NodeStatusReporter::publish_if_due() {
  const auto now = std::chrono::steady_clock::now();
  if (impl_->dirty || now - impl_->last_publish >= kPeriod) publish_now();
}

void NodeStatusReporter::publish_now() {
  auto& m = impl_->msg;
  const auto now = std::chrono::steady_clock::now();
  m.uptime_s(std::chrono::duration<double>(now - impl_->started).count());
  auto& eps = m.endpoints();
  eps.resize(std::min<std::size_t>(impl_->endpoints.size(), 16));
  for (std::size_t i = 0; i < eps.size(); ++i) {
    const auto* e = impl_->endpoints[i];
    eps[i].topic(e->topic_name());
    eps[i].is_writer(e->is_writer());
    eps[i].matched(static_cast<std::uint32_t>(e->matched_count()));
  }
  impl_->writer.write(m);
  impl_->last_publish = now;
  impl_->dirty = false;
}

}  // namespace spikeservo::dds
