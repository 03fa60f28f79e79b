#include "spikeservo/common/initial_pose.hpp"

#include "spikeservo/common/rng.hpp"

namespace spikeservo {

InitialPose sample_initial_pose(std::uint64_t seed, const TaskConfig& task) {
  Rng rng(derive_seed(seed, kSeedStreamInitialPose));
  InitialPose pose;
  for (int i = 0; i < 3; ++i) pose.p_W[i] = rng.uniform(task.initial_min_W[i], task.initial_max_W[i]);
  pose.yaw_rad = 0.0;
  return pose;
}

}  // namespace spikeservo
