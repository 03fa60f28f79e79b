#include "spikeservo/physics/physics_sim.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <fmt/format.h>

namespace spikeservo::physics {

std::string_view to_string(CommandVerdict v) {
  switch (v) {
    case CommandVerdict::Accept: return "accept";
    case CommandVerdict::Stale: return "stale";
    case CommandVerdict::Early: return "early";
    case CommandVerdict::OtherSource: return "other_source";
    case CommandVerdict::Invalid: return "invalid";
  }
  return "?";
}

WatchdogStage watchdog_stage(double since_command_s, double level_after_s, double motors_off_after_s) {
  if (motors_off_after_s > 0.0 && since_command_s >= motors_off_after_s) return WatchdogStage::MotorsOff;
  if (since_command_s >= level_after_s) return WatchdogStage::LevelHold;
  return WatchdogStage::Normal;
}

PhysicsSim::PhysicsSim(const WorldConfig& world, const PhysicsConfig& config)
    : world_(world),
      config_(config),
      controller_params_(config.effective_controller(world.gravity_mps2)),
      bullet_(world, config.vehicle, config.board_collides),
      motors_(config.vehicle),
      controller_(controller_params_, config.physics_rate_hz),
      physics_steps_per_control_(config.physics_steps_per_control()),
      dt_s_(config.physics_dt_s()) {
  switches_.reserve(kMaxPendingSwitches);
}

std::optional<std::string> PhysicsSim::check_request(const EpisodeRequest& r) const {
  if (r.episode_id == 0) return "episode_id must be > 0";
  if (r.num_steps == 0) return "num_steps must be > 0";
  if (r.num_steps > config_.max_steps) {
    return fmt::format("num_steps {} exceeds max_steps {}", r.num_steps, config_.max_steps);
  }
  if (!r.source_schedule.empty()) {
    if (r.source_schedule.size() != r.num_steps) {
      return fmt::format("source_schedule has {} entries; it must be empty or have num_steps = {}",
                         r.source_schedule.size(), r.num_steps);
    }
    const auto none = std::find(r.source_schedule.begin(), r.source_schedule.end(), CommandSource::None);
    if (none != r.source_schedule.end()) {
      return fmt::format("source_schedule[{}] is SOURCE_NONE; every step needs a source", none - r.source_schedule.begin());
    }
  }
  if (!r.pose.p_W.allFinite() || !std::isfinite(r.pose.yaw_rad)) return "initial pose is not finite";
  if (!world_.bounds.contains(r.pose.p_W)) return "initial position is outside the world bounds";
  const double half_height = config_.vehicle.collision_height_m / 2.0;
  if (r.pose.p_W.z() <= half_height) return "initial position is on or below the floor";
  const MarkerConfig& m = world_.marker;
  const Eigen::Vector3d n = m.normal_W.normalized();
  const Eigen::Vector3d d = r.pose.p_W - m.center_W;
  const double clearance = config_.vehicle.collision_radius_m;
  const double along = -d.dot(n);  // depth behind the printed face
  const double lateral = (d + along * n).cwiseAbs().maxCoeff();
  if (along > -clearance && along < m.board_thickness_m + clearance && lateral < m.board_side_m() / 2.0 + clearance) {
    return "initial position intersects the marker board";
  }
  return std::nullopt;
}

void PhysicsSim::start(const EpisodeRequest& request) {
  request_ = request;
  running_ = true;
  step_ = 0;
  tick_ = 0;
  active_ = request.source == CommandSource::None ? latched_ : request.source;
  schedule_overridden_ = false;
  consecutive_missed_ = 0;
  applied_source_ = CommandSource::None;
  applied_sp_ = VelocitySetpoint{};
  last_watchdog_ = false;
  missed_deadlines_ = 0;
  rejected_commands_ = 0;
  late_selections_ = 0;
  bullet_.reset(request.pose);
  // Start as the firmware would be in a steady hover: rotors at hover speed, loops reset.
  const double hover_thrust = config_.vehicle.mass_kg * world_.gravity_mps2 / 4.0;
  motors_.reset(std::sqrt(hover_thrust / config_.vehicle.motor.thrust_coefficient_N_per_radps2));
  controller_.reset(request.pose.yaw_rad);
  status_ = EpisodeStatus{};
  status_.episode_id = request.episode_id;
  status_.seed = request.seed;
  status_.event = EpisodeEvent::Started;
  fill_state();
}

void PhysicsSim::abort(const std::string& reason) {
  if (running_) finish(EpisodeOutcome::Aborted, reason);
}

void PhysicsSim::submit_source_select(const SourceSelect& select) {
  if (select.source == CommandSource::None) return;
  // Between episodes a next-step selection sets the latched source at once: it is what an episode
  // requesting SOURCE_NONE starts with, while an episode that names its source gets that source.
  if (!running_ && select.effective_step == SourceSelect::kNextStep) {
    if (latched_ != select.source) {
      spdlog::info("source {} selected between episodes (requested by {})", to_string(select.source),
                   select.requested_by.empty() ? "?" : select.requested_by);
    }
    note_switch(select, latched_, 0, SourceSwitch::kBetweenEpisodes, false);
    latched_ = select.source;
    active_ = select.source;
    return;
  }
  if (pending_.size() >= 16) {
    spdlog::warn("source selection queue full; dropping the oldest request");
    pending_.erase(pending_.begin());
  }
  pending_.push_back(select);
}

void PhysicsSim::apply_due_selections() {
  for (auto it = pending_.begin(); it != pending_.end();) {
    const bool this_episode = it->episode_id == 0 || it->episode_id == request_.episode_id;
    bool due = it->effective_step == SourceSelect::kNextStep;
    bool late = false;
    if (!due && running_ && this_episode) {
      const auto k = static_cast<std::int64_t>(step_);
      due = it->effective_step <= k;
      late = it->effective_step < k;
      if (late) {
        ++late_selections_;
        spdlog::warn("source selection for step {} arrived at step {}; applied late", it->effective_step, k);
      }
    }
    if (!due) {
      ++it;
      continue;
    }
    if (active_ != it->source) {
      spdlog::info("source {} -> {} at step {} (requested by {})", to_string(active_), to_string(it->source), step_,
                   it->requested_by.empty() ? "?" : it->requested_by);
    }
    note_switch(*it, active_, request_.episode_id, step_, late);
    active_ = it->source;
    latched_ = it->source;
    schedule_overridden_ = running_;
    it = pending_.erase(it);
  }
}

void PhysicsSim::note_switch(const SourceSelect& select, CommandSource previous, std::uint32_t episode_id,
                             std::int64_t step, bool late) {
  if (switches_.size() >= kMaxPendingSwitches) switches_.erase(switches_.begin());  // nobody drains: keep the newest
  switches_.push_back({select.source, previous, episode_id, step, select.effective_step, late, select.requested_by});
}

const VehicleState& PhysicsSim::begin_step() {
  if (running_ && !request_.source_schedule.empty() && !schedule_overridden_) {
    active_ = request_.source_schedule[step_];
  }
  apply_due_selections();
  state_.active_source = active_;
  return state_;
}

CommandVerdict PhysicsSim::check(const VelocityCommand& c, std::string* why, bool any_step) const {
  if (!running_ || c.episode_id != request_.episode_id) return CommandVerdict::Stale;
  if (c.step > step_) return CommandVerdict::Early;
  if (!any_step && c.step < step_) return CommandVerdict::Stale;
  if (c.source != active_) return CommandVerdict::OtherSource;
  const CommandLimits& lim = config_.command_limits;
  if (!c.v_W.allFinite() || !std::isfinite(c.yaw_rate_radps)) {
    if (why) *why = "non-finite value";
    return CommandVerdict::Invalid;
  }
  if ((c.v_W.cwiseAbs().array() > lim.v_max_mps.array()).any() || std::abs(c.yaw_rate_radps) > lim.yaw_rate_max_radps) {
    if (why) {
      *why = fmt::format("out of range: v_W = [{:.3f}, {:.3f}, {:.3f}] m/s, yaw rate {:.3f} rad/s", c.v_W.x(),
                         c.v_W.y(), c.v_W.z(), c.yaw_rate_radps);
    }
    return CommandVerdict::Invalid;
  }
  return CommandVerdict::Accept;
}

void PhysicsSim::apply(const VelocityCommand& cmd) {
  consecutive_missed_ = 0;
  integrate(VelocitySetpoint{cmd.v_W, cmd.yaw_rate_radps, false}, cmd.source, false);
}

void PhysicsSim::apply_watchdog(WatchdogCause cause, double since_command_s) {
  if (cause == WatchdogCause::DeadlineMissed || cause == WatchdogCause::CommandTimeout) ++missed_deadlines_;
  const double off_after = config_.mode == PhysicsMode::Lockstep ? config_.lockstep.motors_off_after_s
                                                                 : config_.realtime.motors_off_after_s;
  VelocitySetpoint sp;
  sp.motors_off = off_after > 0.0 && since_command_s >= off_after;
  const CommandSource silent = active_;
  integrate(sp, CommandSource::None, true);
  if (cause != WatchdogCause::DeadlineMissed) {
    consecutive_missed_ = 0;
    return;
  }
  const std::uint32_t limit = config_.lockstep.source_lost_after_missed_steps;
  if (++consecutive_missed_ >= limit && limit > 0 && running_) {
    finish(EpisodeOutcome::SourceLost,
           fmt::format("no command from {} for {} consecutive steps (up to step {}); the watchdog held the vehicle",
                       to_string(silent), consecutive_missed_, step_ - 1));
  }
}

void PhysicsSim::integrate(const VelocitySetpoint& sp, CommandSource applied_source, bool watchdog) {
  if (!running_) return;
  applied_source_ = applied_source;
  applied_sp_ = sp;
  last_watchdog_ = watchdog;
  for (int j = 0; j < physics_steps_per_control_; ++j) {
    const BodyState& body = bullet_.body();
    const auto& pwm = controller_.update(tick_, sp, body);
    motors_.step(pwm, dt_s_);
    const Eigen::Vector3d v_B = body.q_WB.conjugate() * body.v_W;
    const Wrench w = motors_.wrench(v_B);
    bullet_.step(w.force_B, w.torque_B, dt_s_);
    ++tick_;
    const BodyState& after = bullet_.body();
    if (bullet_.contact() != Contact::None) {
      const char* what = bullet_.contact() == Contact::Board ? "the marker board" : "the floor";
      finish(EpisodeOutcome::Crashed, fmt::format("contact with {} at t = {:.3f} s (step {})", what,
                                                  static_cast<double>(tick_) * dt_s_, step_));
      return;
    }
    if (!after.p_W.allFinite() || !after.v_W.allFinite() || !after.q_WB.coeffs().allFinite() ||
        !after.omega_B.allFinite()) {
      finish(EpisodeOutcome::Aborted, fmt::format("non-finite vehicle state at step {}", step_));
      return;
    }
    if (!world_.bounds.contains(after.p_W)) {
      finish(EpisodeOutcome::OutOfBounds,
             fmt::format("left the world bounds at [{:.2f}, {:.2f}, {:.2f}] m (step {})", after.p_W.x(), after.p_W.y(),
                         after.p_W.z(), step_));
      return;
    }
  }
  ++step_;
  if (step_ >= request_.num_steps) {
    finish(EpisodeOutcome::Completed, fmt::format("completed {} steps", step_));
    return;
  }
  fill_state();
}

void PhysicsSim::finish(EpisodeOutcome outcome, std::string reason) {
  running_ = false;
  fill_state();
  state_.terminal = true;
  state_.crashed = outcome == EpisodeOutcome::Crashed;
  state_.out_of_bounds = outcome == EpisodeOutcome::OutOfBounds;
  state_.sim_time_s = static_cast<double>(tick_) * dt_s_;
  status_.event = EpisodeEvent::Finished;
  status_.outcome = outcome;
  status_.reason = std::move(reason);
  status_.steps_completed = step_;
  status_.missed_deadlines = missed_deadlines_;
  status_.rejected_commands = rejected_commands_;
  status_.sim_time_s = state_.sim_time_s;
  status_.final_p_W = state_.body.p_W;
  status_.final_v_W = state_.body.v_W;
  // Scheduled selections meant for this episode can no longer be reached.
  std::erase_if(pending_, [&](const SourceSelect& s) {
    return s.effective_step != SourceSelect::kNextStep && (s.episode_id == 0 || s.episode_id == request_.episode_id);
  });
}

void PhysicsSim::fill_state() {
  VehicleState& s = state_;
  s.episode_id = request_.episode_id;
  s.step = step_;
  s.episode = {request_.seed, request_.num_steps, request_.snn_weights_version};
  s.sim_time_s = static_cast<double>(step_) * config_.control_period_s;
  s.body = bullet_.body();
  s.active_source = active_;
  s.applied_source = applied_source_;
  s.applied_v_W = applied_sp_.v_W;
  s.applied_yaw_rate_radps = applied_sp_.yaw_rate_radps;
  s.motor_pwm = controller_.motor_pwm();
  s.rotor_speed_radps = motors_.speeds_radps();
  s.terminal = false;
  s.crashed = false;
  s.out_of_bounds = false;
  s.watchdog_active = last_watchdog_;
  s.missed_deadlines = missed_deadlines_;
  s.rejected_commands = rejected_commands_;
}

}  // namespace spikeservo::physics
