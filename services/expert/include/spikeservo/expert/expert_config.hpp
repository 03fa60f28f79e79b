#pragma once
// The privileged PID expert (deploy/config/expert.yaml). Gains are this project's tuning for the
// simulated Crazyflie (docs/expert.md); the velocity limits are the seed paper's.

#include "spikeservo/common/config.hpp"

#include <Eigen/Core>

namespace spikeservo::expert {

struct ExpertConfig {
  // Per axis (x, y, z of W): v = kp * e + ki * integral(e) - kd * v, with e = p* - p.
  Eigen::Vector3d kp{1.5, 1.5, 2.0};     // [1/s]
  Eigen::Vector3d ki{0.02, 0.02, 0.04};  // [1/s^2]
  Eigen::Vector3d kd{0.25, 0.25, 0.25};  // [dimensionless]
  Eigen::Vector3d integral_limit_ms{0.5, 0.5, 0.3};  // |integral(e)| bound [m s]
  Eigen::Vector3d v_max_mps{0.35, 0.35, 0.25};       // output clip; seed paper section 2.1
  double yaw_rate_radps = 0.0;                       // held at zero, as in the paper

  template <class V>
  void visit(V& v) {
    v("kp", kp);
    v("ki", ki);
    v("kd", kd);
    v("integral_limit_ms", integral_limit_ms);
    v("v_max_mps", v_max_mps);
    v("yaw_rate_radps", yaw_rate_radps);
  }
  void validate(const config::Checker& at) const;
};

}  // namespace spikeservo::expert
