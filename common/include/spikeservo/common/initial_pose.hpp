#pragma once

#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"

#include <cstdint>

namespace spikeservo {

// Stream tags for derive_seed(): one per consumer of an episode seed.
inline constexpr std::uint64_t kSeedStreamInitialPose = 1;
inline constexpr std::uint64_t kSeedStreamCamera = 2;

// The initial pose of an episode: uniform over the task's initial box, level, heading +x_W.
InitialPose sample_initial_pose(std::uint64_t seed, const TaskConfig& task);

// An episode request whose initial pose is drawn from `seed` (the CLI's, the tests' and the
// benchmarks' way of naming an episode).
EpisodeRequest seeded_request(std::uint32_t episode_id, std::uint64_t seed, std::uint32_t num_steps,
                              const TaskConfig& task, CommandSource source = CommandSource::Expert);

}  // namespace spikeservo
