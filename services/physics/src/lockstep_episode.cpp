#include "spikeservo/physics/lockstep_episode.hpp"

#include <spdlog/spdlog.h>

namespace spikeservo::physics {

LockstepEpisode::LockstepEpisode(PhysicsSim& sim, bool await_features, double deadline_s)
    : sim_(sim), await_features_(await_features), deadline_s_(deadline_s) {}

LockstepEpisode::Answer LockstepEpisode::take_answer(LockstepPort& port, VelocityCommand& out) {
  while (auto cmd = port.take_command()) {
    std::string why;
    const CommandVerdict verdict = sim_.check(*cmd, &why);
    spdlog::debug("step {}: command from {} for episode {} step {}: {}", sim_.step(), to_string(cmd->source),
                  cmd->episode_id, cmd->step, to_string(verdict));
    switch (verdict) {
      case CommandVerdict::Accept:
        out = *cmd;
        return Answer::Accepted;  // what is left answers later steps, or is another source's
      case CommandVerdict::Invalid:
        log_rejection(*cmd, why);
        sim_.note_rejected_command();
        return Answer::Rejected;
      default:
        ++counters_.ignored_commands;
    }
  }
  return Answer::None;
}

void LockstepEpisode::log_rejection(const VelocityCommand& c, const std::string& why) {
  if (++rejected_logged_ <= 10 || rejected_logged_ % 1000 == 0) {
    spdlog::warn("rejected command from {} for step {}: {}{}", to_string(c.source), c.step, why,
                 rejected_logged_ == 10 ? " (further rejections are logged every 1000th)" : "");
  }
}

void LockstepEpisode::begin() {
  counters_ = {};
  rejected_logged_ = 0;
  missed_logged_ = 0;
  since_command_s_ = 0.0;
}

LockstepCounters LockstepEpisode::run(LockstepPort& port) {
  begin();
  while (open_step(port) && close_step(port)) {
  }
  return counters_;
}

bool LockstepEpisode::open_step(LockstepPort& port) {
  if (!sim_.running() || !port.at_boundary(sim_)) return false;
  port.publish(sim_.begin_step());
  return true;
}

bool LockstepEpisode::close_step(LockstepPort& port) {
  const std::uint32_t episode = sim_.request().episode_id, step = sim_.step();
  VelocityCommand cmd;
  Answer answer = Answer::None;
  bool features = !await_features_;
  for (;;) {
    if (answer == Answer::None) {
      answer = take_answer(port, cmd);
    } else {
      // The other sources' answers to this step: unread, they would keep waking the wait.
      while (port.take_command()) ++counters_.ignored_commands;
    }
    features = features || port.features_arrived(episode, step);
    if ((answer != Answer::None && features) || port.stop_requested()) break;
    if (!port.wait_for_samples()) break;
  }
  if (!features && ++counters_.late_features <= 10) {
    spdlog::warn("no Features for step {} within {:.3f} s; stepping without the camera{}", step, deadline_s_,
                 counters_.late_features == 10 ? " (not logged again this episode)" : "");
  }
  if (port.stop_requested() && answer == Answer::None) {
    sim_.abort("shutdown requested");
    return false;
  }
  port.before_integrate();
  if (answer == Answer::Accepted) {
    since_command_s_ = 0.0;
    sim_.apply(cmd);
  } else {
    since_command_s_ += sim_.config().control_period_s;
    if (answer == Answer::None && (++missed_logged_ <= 10 || missed_logged_ % 1000 == 0)) {
      spdlog::warn("no command from {} for step {} within {:.3f} s: watchdog (zero velocity){}",
                   to_string(sim_.active_source()), step, deadline_s_,
                   missed_logged_ == 10 ? " (further misses are logged every 1000th)" : "");
    }
    sim_.apply_watchdog(answer == Answer::Rejected ? WatchdogCause::CommandRejected : WatchdogCause::DeadlineMissed,
                        since_command_s_);
  }
  port.after_integrate();
  return true;
}

}  // namespace spikeservo::physics
