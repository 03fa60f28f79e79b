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

EpisodeRequest seeded_request(std::uint32_t episode_id, std::uint64_t seed, std::uint32_t num_steps,
                              const TaskConfig& task, CommandSource source) {
  EpisodeRequest r;
  r.episode_id = episode_id;
  r.seed = seed;
  r.pose = sample_initial_pose(seed, task);
  r.num_steps = num_steps;
  r.source = source;
  return r;
}

}  // namespace spikeservo
