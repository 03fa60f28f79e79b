#pragma once
// One episode at a time of the physics world: the DDS-free core that the physics node and the
// in-process harness both drive, step by step, in the same order:
//
//   start(request)
//   while (running()) {
//     submit_source_select(...)        // any selections that arrived
//     publish(begin_step())            // State(k), with the source that must answer it
//     publish(switches()); clear_switches()  // where the selections took effect
//     apply(command) or apply_watchdog(cause)
//   }
//   publish(state())                   // terminal State (terminal = true)
//   publish(finish_status())
//
// Nothing here reads a clock or a random source: the same calls give the same trajectory.

#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/physics/motor_model.hpp"
#include "spikeservo/physics/onboard_controller.hpp"
#include "spikeservo/physics/physics_config.hpp"
#include "spikeservo/physics/quadrotor_world.hpp"

#include <optional>
#include <string>
#include <vector>

namespace spikeservo::physics {

enum class CommandVerdict : std::uint8_t {
  Accept,       // for this episode and step, from the active source, finite and in range
  Stale,        // an earlier step or another episode: ignore
  Early,        // a later step than the current one: ignore (cannot be answered yet)
  OtherSource,  // not the active source: ignore
  Invalid,      // from the active source for this step, but non-finite or out of range: reject
};
std::string_view to_string(CommandVerdict v);

enum class WatchdogCause : std::uint8_t {
  DeadlineMissed,    // lockstep: no command for this step before the deadline (counted)
  CommandRejected,   // lockstep: the active source's command was invalid (counted as rejected)
  CommandTimeout,    // real time: the firmware watchdog tripped (counted as missed)
  AwaitingFirst,     // real time: no command received yet this episode (hover, not counted)
};

// Firmware commander watchdog: what to do after `since_command_s` without a valid setpoint.
enum class WatchdogStage : std::uint8_t { Normal, LevelHold, MotorsOff };
WatchdogStage watchdog_stage(double since_command_s, double level_after_s, double motors_off_after_s);

class PhysicsSim {
 public:
  PhysicsSim(const WorldConfig& world, const PhysicsConfig& config);

  // Why `request` cannot run, or nullopt if it can.
  [[nodiscard]] std::optional<std::string> check_request(const EpisodeRequest& request) const;
  // Resets world and controller to the request's pose. Precondition: check_request() passed.
  void start(const EpisodeRequest& request);
  // Ends a running episode early with outcome Aborted.
  void abort(const std::string& reason);

  // Queues a source selection; it takes effect at the next begin_step() (or at its scheduled step).
  void submit_source_select(const SourceSelect& select);
  // Applies due source selections and returns State(k) for publishing.
  const VehicleState& begin_step();

  // Lockstep: does `cmd` answer the current step? Real time: set `any_step` to accept the
  // newest command for any step already published.
  [[nodiscard]] CommandVerdict check(const VelocityCommand& cmd, std::string* why = nullptr,
                                     bool any_step = false) const;
  // Integrates one control period with an accepted command.
  void apply(const VelocityCommand& cmd);
  // Integrates one control period without a valid command: zero velocity and level, or motors
  // off once `since_command_s` exceeds the configured motors-off time. DeadlineMissed and
  // CommandTimeout count as missed deadlines; lockstep.source_lost_after_missed_steps
  // DeadlineMissed in a row end the episode as SourceLost.
  void apply_watchdog(WatchdogCause cause, double since_command_s = 0.0);
  // Counts a command from the active source that check() found Invalid.
  void note_rejected_command() { ++rejected_commands_; }

  [[nodiscard]] bool running() const { return running_; }
  [[nodiscard]] const VehicleState& state() const { return state_; }
  [[nodiscard]] std::uint32_t step() const { return step_; }
  [[nodiscard]] const EpisodeRequest& request() const { return request_; }
  [[nodiscard]] CommandSource active_source() const { return active_; }
  // The source an episode requesting SOURCE_NONE starts with: the last selection made.
  [[nodiscard]] CommandSource latched_source() const { return latched_; }
  [[nodiscard]] EpisodeStatus finish_status() const { return status_; }
  [[nodiscard]] std::uint32_t late_selections() const { return late_selections_; }
  // The selections applied since the last clear_switches(), in order: where each took effect.
  // The node publishes them (SourceSwitch) after submit_source_select() and begin_step().
  [[nodiscard]] const std::vector<SourceSwitch>& switches() const { return switches_; }
  void clear_switches() { switches_.clear(); }
  [[nodiscard]] const PhysicsConfig& config() const { return config_; }

 private:
  void integrate(const VelocitySetpoint& sp, CommandSource applied_source, bool watchdog);
  void finish(EpisodeOutcome outcome, std::string reason);
  void fill_state();
  void apply_due_selections();
  void note_switch(const SourceSelect& select, CommandSource previous, std::uint32_t episode_id, std::int64_t step,
                   bool late);
  static constexpr std::size_t kMaxPendingSwitches = 16;

  const WorldConfig& world_;
  const PhysicsConfig& config_;
  ControllerParams controller_params_;
  QuadrotorWorld bullet_;
  MotorModel motors_;
  OnboardController controller_;
  int physics_steps_per_control_;
  double dt_s_;

  EpisodeRequest request_;
  bool running_ = false;
  std::uint32_t step_ = 0;
  std::uint64_t tick_ = 0;
  CommandSource active_ = CommandSource::Expert;
  CommandSource latched_ = CommandSource::Expert;
  std::vector<SourceSelect> pending_;
  std::vector<SourceSwitch> switches_;
  bool schedule_overridden_ = false;     // a selection took effect this episode: the schedule no longer applies
  std::uint32_t consecutive_missed_ = 0;  // lockstep deadlines missed in a row
  std::uint32_t late_selections_ = 0;

  // What drove the last interval, reported in the next State.
  CommandSource applied_source_ = CommandSource::None;
  VelocitySetpoint applied_sp_;
  bool last_watchdog_ = false;
  std::uint32_t missed_deadlines_ = 0;
  std::uint32_t rejected_commands_ = 0;

  VehicleState state_;
  EpisodeStatus status_;
};

}  // namespace spikeservo::physics
