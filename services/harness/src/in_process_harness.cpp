#include "spikeservo/harness/in_process_harness.hpp"

#include <stdexcept>

namespace spikeservo::harness {

InProcessHarness::InProcessHarness(const WorldConfig& world, const physics::PhysicsConfig& physics,
                                   const expert::ExpertConfig& expert)
    : sim_(world, physics), expert_(expert, world.task.target_W) {}

void InProcessHarness::set_provider(CommandSource source, CommandProvider provider) {
  if (source == CommandSource::Expert || source == CommandSource::None) {
    throw std::invalid_argument("the expert is built in; providers are for snn and external");
  }
  providers_[source] = std::move(provider);
}

EpisodeRecord InProcessHarness::run(const EpisodeRequest& request, std::span<const SourceSelect> selections,
                                    bool record) {
  if (const auto why = sim_.check_request(request)) throw std::invalid_argument("invalid episode request: " + *why);
  EpisodeRecord rec;
  if (record) {
    rec.states.reserve(request.num_steps + 1);
    rec.expert.reserve(request.num_steps);
  }
  expert_.reset();
  sim_.start(request);
  for (const auto& s : selections) sim_.submit_source_select(s);
  while (sim_.running()) {
    const VehicleState& state = sim_.begin_step();
    const VelocityCommand expert_cmd = expert_.command(state);
    if (record) {
      rec.states.push_back(state);
      rec.expert.push_back(expert_cmd);
    }
    const CommandSource active = state.active_source;
    VelocityCommand cmd;
    if (active == CommandSource::Expert) {
      cmd = expert_cmd;
    } else if (auto it = providers_.find(active); it != providers_.end()) {
      cmd = it->second(state);
    } else {
      sim_.apply_watchdog(physics::WatchdogCause::DeadlineMissed);  // nobody would answer over DDS either
      continue;
    }
    if (sim_.check(cmd) == physics::CommandVerdict::Accept) {
      sim_.apply(cmd);
    } else {
      sim_.note_rejected_command();
      sim_.apply_watchdog(physics::WatchdogCause::CommandRejected);
    }
  }
  if (record) rec.states.push_back(sim_.state());
  rec.status = sim_.finish_status();
  return rec;
}

double final_error_m(const EpisodeStatus& status, const Eigen::Vector3d& target_W) {
  return (status.final_p_W - target_W).norm();
}

}  // namespace spikeservo::harness
