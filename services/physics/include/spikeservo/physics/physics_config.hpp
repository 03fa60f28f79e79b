#pragma once
// Physics service configuration (deploy/config/physics.yaml).

#include "spikeservo/common/config.hpp"
#include "spikeservo/physics/onboard_controller.hpp"
#include "spikeservo/physics/vehicle_params.hpp"

#include <cstdint>
#include <string_view>

namespace spikeservo::physics {

enum class PhysicsMode : std::uint8_t { Lockstep, Realtime };
std::string_view to_string(PhysicsMode m);
bool parse_config_enum(std::string_view text, PhysicsMode& out);

struct LockstepConfig {
  // Wall-clock wait for Command(k) before the step runs on the watchdog (zero velocity).
  double command_deadline_s = 1.0;
  // Simulated time without a valid command after which the motors stop; 0 = never. Lockstep
  // defaults to never so a missing controller costs time, not the vehicle.
  double motors_off_after_s = 0.0;
  // Upper bound on control steps per wall-clock second (0 = as fast as the sources answer), e.g.
  // to watch a lockstep run at a viewable speed. Results do not depend on it.
  double max_steps_per_s = 0.0;
  // Deadlines missed in a row after which the episode ends as SOURCE_LOST (0 = never): a dead
  // source must not turn a 600-step episode into 600 deadlines of wall time. 25 steps = 1 s of
  // simulated hover on the watchdog.
  std::uint32_t source_lost_after_missed_steps = 25;
  // Also wait for the camera's Features(k) before integrating step k, so the camera never falls
  // behind physics (its frames then match the steps the expert flies; see docs/architecture.md).
  bool await_features = false;

  template <class V>
  void visit(V& v) {
    v("command_deadline_s", command_deadline_s);
    v("motors_off_after_s", motors_off_after_s);
    v("max_steps_per_s", max_steps_per_s);
    v("source_lost_after_missed_steps", source_lost_after_missed_steps);
    v("await_features", await_features);
  }
  void validate(const config::Checker& at) const;
};

// The firmware's commander watchdog (COMMANDER_WDT_TIMEOUT_STABILIZE / _SHUTDOWN).
struct RealtimeConfig {
  double level_after_s = 0.5;       // then: level, zero velocity
  double motors_off_after_s = 2.0;  // then: motors stop

  template <class V>
  void visit(V& v) {
    v("level_after_s", level_after_s);
    v("motors_off_after_s", motors_off_after_s);
  }
  void validate(const config::Checker& at) const;
};

// Commands beyond these are rejected, never applied.
struct CommandLimits {
  Eigen::Vector3d v_max_mps{1.0, 1.0, 1.0};
  double yaw_rate_max_radps = 3.49;  // 200 deg/s

  template <class V>
  void visit(V& v) {
    v("v_max_mps", v_max_mps);
    v("yaw_rate_max_radps", yaw_rate_max_radps);
  }
  void validate(const config::Checker& at) const;
};

struct PhysicsConfig {
  PhysicsMode mode = PhysicsMode::Lockstep;
  double physics_rate_hz = 1000.0;
  double control_period_s = 0.04;  // 25 Hz
  std::uint32_t max_steps = 100000;
  // Replace controller.thrust_base_pwm by this model's hover PWM. The firmware's 36000 is tuned
  // for the real vehicle; with the vz loop's ki = 15, a base 1750 PWM short of hover costs an
  // 11.7 cm altitude sag before the integrator catches up (docs/physics.md).
  bool trim_thrust_base_to_hover = true;
  // false: the marker board is only a picture, with nothing to collide with, as the seed paper's
  // "floating" marker may be. For the counterfactual of docs/results.md; a real board is solid.
  bool board_collides = true;
  LockstepConfig lockstep;
  RealtimeConfig realtime;
  CommandLimits command_limits;
  VehicleParams vehicle;
  ControllerParams controller;

  template <class V>
  void visit(V& v) {
    v("mode", mode);
    v("physics_rate_hz", physics_rate_hz);
    v("control_period_s", control_period_s);
    v("max_steps", max_steps);
    v("trim_thrust_base_to_hover", trim_thrust_base_to_hover);
    v("board_collides", board_collides);
    v("lockstep", lockstep);
    v("realtime", realtime);
    v("command_limits", command_limits);
    v("vehicle", vehicle);
    v("controller", controller);
  }
  void validate(const config::Checker& at) const;
  [[nodiscard]] int physics_steps_per_control() const;
  [[nodiscard]] double physics_dt_s() const { return 1.0 / physics_rate_hz; }
  // The motor PWM at which four rotors carry the vehicle's weight in gravity g.
  [[nodiscard]] double hover_pwm(double gravity_mps2) const;
  // The controller gains as flown: thrust base trimmed to hover when configured.
  [[nodiscard]] ControllerParams effective_controller(double gravity_mps2) const;
};

}  // namespace spikeservo::physics
