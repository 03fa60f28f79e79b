#include "expert_node.hpp"

#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/expert/pid_expert.hpp"
#include "spikeservo/msgs/adapters.hpp"

#include <spdlog/spdlog.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <fmt/format.h>

namespace spikeservo::expert {
namespace {

namespace wire = spikeservo::msg;

class ExpertNode {
 public:
  ExpertNode(dds::NodeRuntime& rt, const ExpertConfig& cfg, const Eigen::Vector3d& target_W)
      : shutdown_(*rt.shutdown),
        participant_(rt.participant),
        state_reader_(participant_, dds::topics::kState, rt.ns, dds::qos::kLockstep),
        command_writer_(participant_, dds::topics::kCommand, rt.ns),
        reporter_(participant_, rt.node),
        expert_(cfg, target_W) {
    reporter_.track(state_reader_);
    reporter_.track(command_writer_);
    ws_.attach(state_reader_.data_condition()).attach(shutdown_.guard());
  }

  void run() {
    reporter_.refuse_duplicate();  // one per kind and namespace
    reporter_.set_state(dds::NodeState::Idle);
    while (!shutdown_.requested()) {
      ws_.wait(dds::NodeStatusReporter::kPeriod);
      while (state_reader_.take(state_msg_)) answer();
      reporter_.publish_if_due();
    }
    reporter_.set_state(dds::NodeState::Stopping);
    reporter_.publish_now();
    spdlog::info("shutting down after {} commands", answered_);
  }

 private:
  void answer() {
    // The terminal State ends the episode; nobody waits for an answer to it.
    if (state_msg_.terminal()) {
      reporter_.set_state(dds::NodeState::Idle);
      return;
    }
    const auto state = msgs::from_msg(state_msg_);
    if (!state) {
      spdlog::warn("ignoring malformed State (episode {}, step {})", state_msg_.episode_id(), state_msg_.step());
      return;
    }
    msgs::to_msg(expert_.command(*state), command_msg_);
    command_writer_.write(command_msg_);
    ++answered_;
    reporter_.set_state(dds::NodeState::Running);
    reporter_.set_progress(state->episode_id, state->step);
    reporter_.set_detail(fmt::format("commands={}", answered_));
  }

  dds::ShutdownSignal& shutdown_;
  dds::Participant participant_;
  dds::Reader<wire::StatePubSubType> state_reader_;
  dds::Writer<wire::CommandPubSubType> command_writer_;
  dds::NodeStatusReporter reporter_;
  dds::WaitSet ws_;
  PidExpert expert_;
  wire::State state_msg_;
  wire::Command command_msg_;
  std::uint64_t answered_ = 0;
};

}  // namespace

int run_expert_node(const ServiceOptions& options) {
  const auto world = options.load_world();
  const auto cfg = options.load_config<ExpertConfig>();
  if (options.print_config_if_requested(cfg)) return 0;
  dds::NodeRuntime rt = dds::make_node_runtime(options);
  spdlog::info("target p* = [{:.3f}, {:.3f}, {:.3f}] m", world.task.target_W.x(), world.task.target_W.y(),
               world.task.target_W.z());
  ExpertNode node(rt, cfg, world.task.target_W);
  node.run();
  return 0;
}

}  // namespace spikeservo::expert
