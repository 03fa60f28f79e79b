#pragma once
// The privileged expert: a PID outer loop from the true position and velocity to a world-frame
// velocity command toward the target p*. It sees what the SNN never does (State's p_W, v_W).

#include "spikeservo/common/episode_tracker.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/expert/expert_config.hpp"

namespace spikeservo::expert {

class PidExpert {
 public:
  PidExpert(const ExpertConfig& config, const Eigen::Vector3d& target_W);

  // Clears the integrator; done automatically when a State begins an episode (EpisodeTracker).
  void reset();
  // The command answering State(k).
  VelocityCommand command(const VehicleState& state);

  [[nodiscard]] const Eigen::Vector3d& integral() const { return integral_; }
  [[nodiscard]] const Eigen::Vector3d& target_W() const { return target_W_; }

 private:
  const ExpertConfig& c_;
  Eigen::Vector3d target_W_;
  Eigen::Vector3d integral_ = Eigen::Vector3d::Zero();
  EpisodeTracker episode_;
  double last_time_s_ = 0.0;
  bool fresh_ = true;
};

}  // namespace spikeservo::expert
