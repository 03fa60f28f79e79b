#pragma once
// The SNN learner (deploy/config/snn_learner.yaml): seed paper Algorithm 1 run as the service that
// drives the episodes. Defaults are the paper's where it gives them (1,000 episodes, rollouts of
// 100 to 600 control steps, expert flying); docs/snn.md explains the rest.

#include "spikeservo/common/config.hpp"
#include "spikeservo/snn/snn_config.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace spikeservo::learner {

// snn_inference keeps its 8 newest weights sets (weights_kept), and a plan flies a version up to
// `workers` old, so more workers than that could name a set it no longer has.
inline constexpr std::uint32_t kMaxWorkers = 8;

// Rollout length of episode i (0-based) of N: linear from start_steps to end_steps over the first
// ramp_episodes (0 = over all N), then end_steps.
struct CurriculumConfig {
  std::uint32_t start_steps = 100;  // paper Algorithm 1
  std::uint32_t end_steps = 600;    // paper Algorithm 1 (24 s at 25 Hz)
  std::uint32_t ramp_episodes = 0;

  template <class V>
  void visit(V& v) {
    v("start_steps", start_steps);
    v("end_steps", end_steps);
    v("ramp_episodes", ramp_episodes);
  }
  void validate(const config::Checker& at) const;
};

enum class DaggerMode : std::uint8_t { Episode, Step };
bool parse_config_enum(std::string_view text, DaggerMode& out);
std::string_view to_string(DaggerMode mode);

// DAgger-style closed-loop fine-tuning: from episode start_episode on, the SNN flies with
// probability beta (the whole episode, or each step), and the expert still labels every step.
struct DaggerConfig {
  double beta = 0.0;  // 0 = the expert flies every step, as in the paper
  DaggerMode mode = DaggerMode::Episode;
  std::uint32_t start_episode = 0;

  template <class V>
  void visit(V& v) {
    v("beta", beta);
    v("mode", mode);
    v("start_episode", start_episode);
  }
  void validate(const config::Checker& at) const;
};

struct LearnerConfig {
  std::uint32_t episodes = 1000;  // paper Algorithm 1
  std::uint64_t seed = 1;         // episode plans (initial poses, DAgger draws) and weight init
  CurriculumConfig curriculum;
  DaggerConfig dagger;
  std::uint32_t publish_every = 1;     // publish SnnWeights after every N trained episodes (and at the end)
  std::uint32_t checkpoint_every = 1;  // write the checkpoint and flush the log every N episodes (and at the end)
  // An episode that crashed or left the bounds still has expert labels up to its end; train on it.
  bool train_on_failed_episodes = true;
  std::uint32_t max_attempts = 3;      // a dropped episode (missing samples, aborted) is re-run this often, then skipped
  // Worker sets flying episodes at once (docs/training.md): plan i flies the weights published
  // after episode i - workers was handled, so results depend on (seed, workers), not on timing.
  std::uint32_t workers = 1;
  double connect_timeout_s = 30.0;     // to find physics, the camera and the expert at start
  double sample_grace_s = 2.0;         // after FINISHED, how long to wait for the episode's last samples
  double episode_timeout_s = 0.0;      // no FINISHED after this long = episode lost; 0 = 10 s + 0.5 s per step
  std::string run_dir;                 // checkpoints/ and train_log.jsonl go here; empty = $SPIKESERVO_RUN_DIR or ./run
  snn::SnnConfig snn;

  template <class V>
  void visit(V& v) {
    v("episodes", episodes);
    v("seed", seed);
    v("curriculum", curriculum);
    v("dagger", dagger);
    v("publish_every", publish_every);
    v("checkpoint_every", checkpoint_every);
    v("train_on_failed_episodes", train_on_failed_episodes);
    v("max_attempts", max_attempts);
    v("workers", workers);
    v("connect_timeout_s", connect_timeout_s);
    v("sample_grace_s", sample_grace_s);
    v("episode_timeout_s", episode_timeout_s);
    v("run_dir", run_dir);
    v("snn", snn);
  }
  void validate(const config::Checker& at) const;
};

// Rollout length of episode `index` (0-based) under `c` for a run of `episodes` episodes.
std::uint32_t curriculum_steps(const CurriculumConfig& c, std::uint32_t index, std::uint32_t episodes);

// The run options every training driver takes (snn_learner, `spikeservo train --in-process`,
// deploy/train.sh): each one set overrides its config key.
struct LearnerRunOptions {
  bool resume = false;
  std::string run_dir;                    // run_dir
  std::optional<std::uint32_t> episodes;  // episodes
  std::optional<double> dagger_beta;      // dagger.beta
  std::optional<std::uint32_t> workers;   // workers

  // As --set overrides, appended after the caller's (so they win).
  void append_overrides(std::vector<std::string>& overrides) const;
};

}  // namespace spikeservo::learner
