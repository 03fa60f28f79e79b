#include "spikeservo/physics/physics_config.hpp"

#include "spikeservo/physics/motor_model.hpp"

#include <cmath>

namespace spikeservo::physics {

std::string_view to_string(PhysicsMode m) { return m == PhysicsMode::Lockstep ? "lockstep" : "realtime"; }

bool parse_config_enum(std::string_view text, PhysicsMode& out) {
  if (text == "lockstep") out = PhysicsMode::Lockstep;
  else if (text == "realtime") out = PhysicsMode::Realtime;
  else return false;
  return true;
}

void LockstepConfig::validate(const config::Checker& at) const {
  at.in_range("command_deadline_s", command_deadline_s, 1e-3, 3600.0);
  at.non_negative("motors_off_after_s", motors_off_after_s);
  at.non_negative("max_steps_per_s", max_steps_per_s);
}

void RealtimeConfig::validate(const config::Checker& at) const {
  at.positive("level_after_s", level_after_s);
  at.require(motors_off_after_s == 0.0 || motors_off_after_s > level_after_s, "motors_off_after_s",
             "must exceed level_after_s (or be 0 = never)");
}

void CommandLimits::validate(const config::Checker& at) const {
  at.all_positive("v_max_mps", v_max_mps);
  at.positive("yaw_rate_max_radps", yaw_rate_max_radps);
}

double PhysicsConfig::hover_pwm(double gravity_mps2) const {
  const double thrust_per_rotor = vehicle.mass_kg * gravity_mps2 / 4.0;
  return speed_to_pwm(vehicle.motor, std::sqrt(thrust_per_rotor / vehicle.motor.thrust_coefficient_N_per_radps2));
}

ControllerParams PhysicsConfig::effective_controller(double gravity_mps2) const {
  ControllerParams c = controller;
  if (trim_thrust_base_to_hover) c.thrust_base_pwm = hover_pwm(gravity_mps2);
  return c;
}

int PhysicsConfig::physics_steps_per_control() const {
  return static_cast<int>(std::lround(control_period_s * physics_rate_hz));
}

void PhysicsConfig::validate(const config::Checker& at) const {
  at.in_range("physics_rate_hz", physics_rate_hz, 100.0, 100000.0);
  at.in_range("control_period_s", control_period_s, 1e-3, 1.0);
  const double ratio = control_period_s * physics_rate_hz;
  at.require(std::abs(ratio - std::round(ratio)) < 1e-9, "control_period_s",
             "must be a whole number of physics steps");
  at.require(max_steps > 0, "max_steps", "must be > 0");
  lockstep.validate(at.at("lockstep"));
  realtime.validate(at.at("realtime"));
  command_limits.validate(at.at("command_limits"));
  vehicle.validate(at.at("vehicle"));
  controller.validate(at.at("controller"));
  for (auto [key, rate] : {std::pair{"controller.velocity_rate_hz", controller.velocity_rate_hz},
                           {"controller.attitude_rate_hz", controller.attitude_rate_hz}}) {
    const double r = physics_rate_hz / rate;
    at.require(r >= 1.0 && std::abs(r - std::round(r)) < 1e-9, key, "must divide physics_rate_hz");
  }
}

}  // namespace spikeservo::physics
