#pragma once
// Rotor model: firmware PWM command -> rotor speed (first-order lag) -> thrust and yaw moment.
// Rotor order M1..M4 = front-right, back-right, back-left, front-left. M1 and M3 spin
// counter-clockwise seen from above (reaction moment -z_B), M2 and M4 clockwise (+z_B), as in
// gym-pybullet-drones' cf2x model.

#include "spikeservo/physics/vehicle_params.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>

namespace spikeservo::physics {

using Quad = std::array<double, 4>;

// Position of rotor i in B [m], and its spin sign (+1 = reaction moment along +z_B).
Eigen::Vector3d rotor_position_B(const VehicleParams& p, int i);
constexpr std::array<double, 4> kRotorMomentSign{-1.0, +1.0, -1.0, +1.0};

// Steady-state rotor speed for a PWM command [rad/s].
double pwm_to_speed_radps(const MotorParams& m, double pwm);
// The PWM that holds `speed` in steady state (inverse of pwm_to_speed_radps above the dead band).
double speed_to_pwm(const MotorParams& m, double speed_radps);

struct Wrench {
  Eigen::Vector3d force_B = Eigen::Vector3d::Zero();   // [N]
  Eigen::Vector3d torque_B = Eigen::Vector3d::Zero();  // [N m], about the centre of mass
};

class MotorModel {
 public:
  explicit MotorModel(const VehicleParams& params);

  void reset(double speed_radps = 0.0);
  // Advances the rotor speeds by dt toward the PWM commands' steady-state speeds.
  void step(const Quad& pwm, double dt_s);
  [[nodiscard]] const Quad& speeds_radps() const { return speed_; }
  // Rotor thrusts and moments plus body drag, for body velocity v_B [m/s].
  [[nodiscard]] Wrench wrench(const Eigen::Vector3d& v_B) const;

 private:
  const VehicleParams& p_;
  std::array<Eigen::Vector3d, 4> r_B_;
  Quad speed_{};
};

}  // namespace spikeservo::physics
