#include "spikeservo/snn_learner/episode_planner.hpp"

#include "spikeservo/common/initial_pose.hpp"

namespace spikeservo::learner {

namespace {
// Stream tag of the planner's generator (common/initial_pose.hpp holds the others).
constexpr std::uint64_t kSeedStreamPlanner = 101;
}  // namespace

EpisodeRequest EpisodePlan::request(std::uint32_t episode_id) const {
  EpisodeRequest r;
  r.episode_id = episode_id;
  r.seed = seed;
  r.pose = pose;
  r.num_steps = num_steps;
  r.source = source;
  r.source_schedule = schedule;
  return r;
}

EpisodePlanner::EpisodePlanner(const LearnerConfig& config, const TaskConfig& task)
    : config_(config), task_(task), rng_(derive_seed(config.seed, kSeedStreamPlanner)) {}

EpisodePlan EpisodePlanner::next() {
  EpisodePlan p;
  p.index = next_index_++;
  p.seed = rng_();
  p.pose = sample_initial_pose(p.seed, task_);
  p.num_steps = curriculum_steps(config_.curriculum, p.index, config_.episodes);
  const DaggerConfig& d = config_.dagger;
  // Draws happen whatever beta is, so changing beta changes who flies, never the poses.
  if (d.mode == DaggerMode::Episode) {
    const bool snn = rng_.uniform01() < d.beta && p.index >= d.start_episode;
    p.source = snn ? CommandSource::Snn : CommandSource::Expert;
    p.snn_steps = snn ? p.num_steps : 0;
  } else {
    p.source = CommandSource::Expert;
    const bool active = p.index >= d.start_episode && d.beta > 0.0;
    if (active) p.schedule.resize(p.num_steps, CommandSource::Expert);
    for (std::uint32_t k = 0; k < p.num_steps; ++k) {
      const bool snn = rng_.uniform01() < d.beta;
      if (active && snn) {
        p.schedule[k] = CommandSource::Snn;
        ++p.snn_steps;
      }
    }
  }
  return p;
}

void EpisodePlanner::restore(std::uint32_t next_index, const std::array<std::uint64_t, 4>& rng_state) {
  next_index_ = next_index;
  rng_.set_state(rng_state);
}

}  // namespace spikeservo::learner
