#pragma once
// What each training episode is: its seed (hence its initial pose, via sample_initial_pose), its
// rollout length from the curriculum, and who flies it. Plans are drawn in order from one seeded
// generator whose state is part of the checkpoint, so a resumed run plans the same episodes.

#include "spikeservo/common/rng.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/snn_learner/learner_config.hpp"

#include <array>
#include <cstdint>
#include <vector>

namespace spikeservo::learner {

struct EpisodePlan {
  std::uint32_t index = 0;  // 0-based position in the run
  std::uint64_t seed = 0;   // the EpisodeRequest seed; the initial pose is drawn from it
  InitialPose pose;
  std::uint32_t num_steps = 0;
  CommandSource source = CommandSource::Expert;  // with an empty schedule
  std::vector<CommandSource> schedule;           // per-step driver (DAgger per step), else empty
  std::uint32_t snn_steps = 0;                   // steps the SNN is scheduled to fly

  // The request for attempt `episode_id` of this plan.
  [[nodiscard]] EpisodeRequest request(std::uint32_t episode_id) const;
};

class EpisodePlanner {
 public:
  EpisodePlanner(const LearnerConfig& config, const TaskConfig& task);

  // The plan of episode `next_index()`; advances the generator and the index.
  EpisodePlan next();

  [[nodiscard]] std::uint32_t next_index() const { return next_index_; }
  [[nodiscard]] std::array<std::uint64_t, 4> rng_state() const { return rng_.state(); }
  // Resumes planning at `next_index` with the generator state saved after planning episode
  // next_index - 1.
  void restore(std::uint32_t next_index, const std::array<std::uint64_t, 4>& rng_state);

 private:
  LearnerConfig config_;
  TaskConfig task_;
  Rng rng_;
  std::uint32_t next_index_ = 0;
};

}  // namespace spikeservo::learner
