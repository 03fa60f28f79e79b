#pragma once
// The Python environment's own settings (reward, episode length, action bound). Defaults only:
// a user changes them with "env:KEY=VALUE" in `set=`, as the other services' keys
// (docs/python.md, "Configuration").

#include "spikeservo/common/config.hpp"

#include <Eigen/Core>

#include <cstdint>

namespace spikeservo::env {

// r_k = -distance_weight * ||p_{k+1} - p*|| - crash_penalty [crashed] - out_of_bounds_penalty [left the box]
struct RewardConfig {
  double distance_weight = 1.0;        // [1/m]
  double crash_penalty = 10.0;         // once, on the step that crashes
  double out_of_bounds_penalty = 10.0; // once, on the step that leaves the flight box

  template <class V>
  void visit(V& v) {
    v("distance_weight", distance_weight);
    v("crash_penalty", crash_penalty);
    v("out_of_bounds_penalty", out_of_bounds_penalty);
  }
  void validate(const config::Checker& at) const;
};

struct EnvConfig {
  std::uint32_t steps = 600;  // control steps per episode (the seed paper's 24 s at 25 Hz)
  // The action is clipped to this per axis [m/s], world frame: the expert's and the SNN readout's
  // bound (seed paper, section 2.1). It must not exceed physics's command_limits.v_max_mps.
  Eigen::Vector3d action_v_max_mps{0.35, 0.35, 0.25};
  RewardConfig reward;

  template <class V>
  void visit(V& v) {
    v("steps", steps);
    v("action_v_max_mps", action_v_max_mps);
    v("reward", reward);
  }
  void validate(const config::Checker& at) const;
};

}  // namespace spikeservo::env
