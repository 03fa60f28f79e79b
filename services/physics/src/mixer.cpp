#include "spikeservo/physics/mixer.hpp"

#include <algorithm>

namespace spikeservo::physics {

std::array<double, 4> mix_quad_x(const ControlOutput& c) {
  const double r = c.roll / 2.0;
  const double p = c.pitch / 2.0;
  std::array<double, 4> m{
      c.thrust_pwm - r - p - c.yaw,  // M1 front-right
      c.thrust_pwm - r + p + c.yaw,  // M2 back-right
      c.thrust_pwm + r + p - c.yaw,  // M3 back-left
      c.thrust_pwm + r - p + c.yaw,  // M4 front-left
  };
  const double highest = *std::max_element(m.begin(), m.end());
  const double reduce = highest > kPwmMax ? highest - kPwmMax : 0.0;
  for (double& v : m) v = std::clamp(v - reduce, 0.0, kPwmMax);
  return m;
}

}  // namespace spikeservo::physics
