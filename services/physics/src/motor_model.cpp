#include "spikeservo/physics/motor_model.hpp"

#include <algorithm>
#include <cmath>

namespace spikeservo::physics {

Eigen::Vector3d rotor_position_B(const VehicleParams& p, int i) {
  const double a = p.arm_length_m / std::sqrt(2.0);
  // front-right, back-right, back-left, front-left in FLU
  static constexpr std::array<std::array<double, 2>, 4> kSigns{{{+1, -1}, {-1, -1}, {-1, +1}, {+1, +1}}};
  return {kSigns[static_cast<std::size_t>(i)][0] * a, kSigns[static_cast<std::size_t>(i)][1] * a, 0.0};
}

double pwm_to_speed_radps(const MotorParams& m, double pwm) {
  if (pwm < m.min_spinning_pwm) return 0.0;
  return std::min(m.pwm_to_speed_slope_radps * pwm + m.pwm_to_speed_offset_radps, m.max_speed_radps);
}

double speed_to_pwm(const MotorParams& m, double speed_radps) {
  return (speed_radps - m.pwm_to_speed_offset_radps) / m.pwm_to_speed_slope_radps;
}

MotorModel::MotorModel(const VehicleParams& params) : p_(params) {
  for (int i = 0; i < 4; ++i) r_B_[static_cast<std::size_t>(i)] = rotor_position_B(params, i);
}

void MotorModel::reset(double speed_radps) { speed_.fill(speed_radps); }

void MotorModel::step(const Quad& pwm, double dt_s) {
  const MotorParams& m = p_.motor;
  for (std::size_t i = 0; i < 4; ++i) {
    const double target = pwm_to_speed_radps(m, pwm[i]);
    const double tau = target > speed_[i] ? m.time_constant_up_s : m.time_constant_down_s;
    // Exact discretisation of d(omega)/dt = (target - omega) / tau over dt.
    speed_[i] += (1.0 - std::exp(-dt_s / tau)) * (target - speed_[i]);
  }
}

Wrench MotorModel::wrench(const Eigen::Vector3d& v_B) const {
  const MotorParams& m = p_.motor;
  Wrench w;
  double speed_sum = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const double thrust = m.thrust_coefficient_N_per_radps2 * speed_[i] * speed_[i];
    const Eigen::Vector3d f(0.0, 0.0, thrust);
    w.force_B += f;
    w.torque_B += r_B_[i].cross(f);
    w.torque_B.z() += kRotorMomentSign[i] * m.moment_coefficient_m * thrust;
    speed_sum += speed_[i];
  }
  w.force_B -= (p_.drag_coefficient_kg_per_rad * speed_sum).cwiseProduct(v_B);
  return w;
}

}  // namespace spikeservo::physics
