#pragma once
// The firmware's legacy quad-X mixer (power_distribution_quadrotor.c), written in FLU axes:
// roll > 0 lifts the left side, pitch > 0 lowers the nose, yaw > 0 turns counter-clockwise.
// The firmware's own pitch and yaw outputs are the negatives of these (its legacy conventions),
// so its m1 = T - r + p + y becomes m1 = T - r - p - y here. Motor values are PWM [0, 65535];
// when one exceeds the maximum, all are lowered equally, which keeps the attitude authority.

#include <array>

namespace spikeservo::physics {

struct ControlOutput {
  double thrust_pwm = 0.0;  // collective [PWM]
  double roll = 0.0;        // rate-loop outputs, firmware int16 range
  double pitch = 0.0;
  double yaw = 0.0;
};

inline constexpr double kPwmMax = 65535.0;

std::array<double, 4> mix_quad_x(const ControlOutput& c);

}  // namespace spikeservo::physics
