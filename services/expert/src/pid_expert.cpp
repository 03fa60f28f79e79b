#include "spikeservo/expert/pid_expert.hpp"

#include <algorithm>

namespace spikeservo::expert {

void ExpertConfig::validate(const config::Checker& at) const {
  at.all_non_negative("kp", kp);
  at.all_non_negative("ki", ki);
  at.all_non_negative("kd", kd);
  at.all_non_negative("integral_limit_ms", integral_limit_ms);
  at.all_positive("v_max_mps", v_max_mps);
  at.in_range("yaw_rate_radps", yaw_rate_radps, -3.0, 3.0);
}

PidExpert::PidExpert(const ExpertConfig& config, const Eigen::Vector3d& target_W) : c_(config), target_W_(target_W) {}

void PidExpert::reset() {
  integral_.setZero();
  fresh_ = true;
}

VelocityCommand PidExpert::command(const VehicleState& s) {
  if (episode_.begins(s.episode_id, s.step)) reset();
  // dt from simulated time, so the expert follows whatever control period physics runs.
  const double dt = fresh_ ? 0.0 : std::max(0.0, s.sim_time_s - last_time_s_);
  fresh_ = false;
  last_time_s_ = s.sim_time_s;

  const Eigen::Vector3d e = target_W_ - s.body.p_W;
  VelocityCommand cmd;
  cmd.episode_id = s.episode_id;
  cmd.step = s.step;
  cmd.source = CommandSource::Expert;
  cmd.yaw_rate_radps = c_.yaw_rate_radps;
  for (int i = 0; i < 3; ++i) {
    const double unsat_without_i = c_.kp[i] * e[i] - c_.kd[i] * s.body.v_W[i];
    const double candidate = std::clamp(integral_[i] + e[i] * dt, -c_.integral_limit_ms[i], c_.integral_limit_ms[i]);
    const double u = unsat_without_i + c_.ki[i] * candidate;
    // Anti-windup by conditional integration: keep the new integral unless the output is
    // saturated and integrating would push it further into saturation.
    const bool saturated = std::abs(u) > c_.v_max_mps[i];
    const bool winding = (u > 0.0) == (e[i] > 0.0);
    if (!(saturated && winding)) integral_[i] = candidate;
    cmd.v_W[i] = std::clamp(unsat_without_i + c_.ki[i] * integral_[i], -c_.v_max_mps[i], c_.v_max_mps[i]);
  }
  return cmd;
}

}  // namespace spikeservo::expert
