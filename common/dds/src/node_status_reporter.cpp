#include "spikeservo/dds/node_status_reporter.hpp"

#include "spikeservo/dds/topics.hpp"

#include <spikeservo/msg/NodeStatusPubSubTypes.h>
#include <unistd.h>

#include <fmt/format.h>

#include <array>
#include <stdexcept>
#include <thread>

namespace spikeservo::dds {

struct NodeStatusReporter::Impl {
  Impl(Participant& p, std::string node_name)
      : writer(p, topics::kNodeStatus), started(std::chrono::steady_clock::now()) {
    msg.node(std::move(node_name));
    msg.pid(static_cast<std::uint32_t>(getpid()));
    std::array<char, 64> host{};
    gethostname(host.data(), host.size() - 1);
    msg.host(host.data());
    msg.participant(p.id());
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
  namespace Bounds = spikeservo::msg::NodeStatus_Constants;
  eps.resize(std::min<std::size_t>(impl_->endpoints.size(), Bounds::MAX_ENDPOINTS));
  for (std::size_t i = 0; i < eps.size(); ++i) {
    const auto* e = impl_->endpoints[i];
    eps[i].topic(e->topic_name());
    eps[i].is_writer(e->is_writer());
    eps[i].matched(static_cast<std::uint32_t>(e->matched_count()));
    auto peers = e->matched_participants();
    // A full list may leave one out; readiness then goes by the count alone.
    if (peers.size() > Bounds::MAX_MATCHED_PARTICIPANTS) peers.resize(Bounds::MAX_MATCHED_PARTICIPANTS);
    auto& out = eps[i].matched_participants();
    out.clear();
    for (const auto& id : peers) out.emplace_back(id);
  }
  impl_->writer.write(m);
  impl_->last_publish = now;
  impl_->dirty = false;
}

void NodeStatusReporter::refuse_duplicate(std::chrono::milliseconds settle, std::chrono::milliseconds limit) {
  publish_now();
  auto& me = impl_->msg;
  Reader<spikeservo::msg::NodeStatusPubSubType> peers(impl_->writer.participant(), topics::kNodeStatus);
  wait_for_settled_matches({&peers}, settle, limit, [] { return true; });
  // The latched samples of the writers just matched follow the match within a heartbeat.
  const auto until = std::chrono::steady_clock::now() + settle;
  spikeservo::msg::NodeStatus m;
  while (std::chrono::steady_clock::now() < until) {
    while (peers.take(m)) {
      const bool same_name = m.node() == me.node();
      const bool itself = m.pid() == me.pid() && m.host() == me.host();
      if (!same_name || itself || m.state() == static_cast<std::uint8_t>(NodeState::Stopping)) continue;
      const double mine = std::chrono::duration<double>(std::chrono::steady_clock::now() - impl_->started).count();
      // Its uptime is from its last sample, up to one period old: where that leaves the order
      // open, host and pid decide.
      const double theirs = m.uptime_s(), period_s = std::chrono::duration<double>(kPeriod).count();
      const bool it_is_older = theirs > mine || (theirs + period_s >= mine && std::pair(m.host().to_string(), m.pid()) <
                                                                               std::pair(me.host().to_string(), me.pid()));
      if (!it_is_older) continue;
      throw std::runtime_error(fmt::format(
          "another {} already runs on DDS domain {} (pid {} on host {}, up {:.1f} s): two of one kind in one "
          "namespace would both answer the same topics; stop it, or start this one with another --namespace",
          me.node().to_string(), impl_->writer.participant().domain_id(), m.pid(), m.host().to_string(), m.uptime_s()));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace spikeservo::dds
