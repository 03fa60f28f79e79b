#pragma once
// The learner's DDS-free core: seed paper Algorithm 1 between episodes. It plans each episode,
// judges what came back (train, re-run or skip), trains with the SNN core, and owns everything a
// resumed run needs: the trainer (weights, Adam, episode counter), the planner's generator, the
// published weights version and the metrics log. The node only moves samples.
//
// Run directory layout:
//   checkpoints/training_state.safetensors  resumable state (atomic; written every checkpoint_every)
//   checkpoints/latest.safetensors          the newest weights, a plain weights file (snn_inference --weights)
//   checkpoints/published-v<N>.safetensors  the weights published as version N (re-published on resume)
//   train_log.jsonl                         one line per episode attempt; cut back to the checkpoint on resume

#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/snn/snn_trainer.hpp"
#include "spikeservo/snn_learner/episode_planner.hpp"
#include "spikeservo/snn_learner/episode_recorder.hpp"
#include "spikeservo/snn_learner/learner_config.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <string_view>

namespace spikeservo::learner {

// One line of train_log.jsonl.
struct EpisodeRecord {
  std::uint32_t index = 0;
  std::uint32_t attempt = 1;
  std::uint32_t episode_id = 0;
  std::uint64_t seed = 0;
  Eigen::Vector3d p0_W = Eigen::Vector3d::Zero();
  std::uint32_t num_steps = 0;
  std::uint32_t snn_steps = 0;
  std::uint32_t steps_completed = 0;
  std::string outcome;  // physics's outcome ("completed", ...) or "lost" when no status came
  bool trained = false;
  std::string dropped;  // why it was not trained (empty when trained)
  snn::SnnLoss<float> loss;
  double final_error_m = 0.0;
  Eigen::Vector3d final_error_W = Eigen::Vector3d::Zero();  // p_final - p*
  double marker_lost_fraction = 0.0;
  std::uint32_t missed_deadlines = 0;
  std::uint32_t weights_version = 0;  // version published before this episode flew
  double wall_time_s = 0.0;           // physics's episode wall time
  double physics_time_s = 0.0;        // of which integrating
  double camera_time_s = 0.0;         // the camera's summed per-frame compute
  double train_time_s = 0.0;          // forward + BPTT + Adam

  [[nodiscard]] nlohmann::json to_json() const;
};

enum class Verdict { Train, Retry, Skip };

class SnnLearner {
 public:
  SnnLearner(const LearnerConfig& config, const TaskConfig& task);

  // A new run: refuses (std::runtime_error) a run directory that already holds a checkpoint, so
  // nothing is overwritten by accident; creates checkpoints/ and a fresh log.
  void start_fresh();
  // Continues from run_dir's checkpoint. Throws std::runtime_error with a clear message when
  // there is none, it is corrupt, or it was written by a run with another plan (seed, episodes,
  // curriculum, DAgger), model or training section (loss, optimiser); nothing is changed then.
  void resume();

  [[nodiscard]] bool done() const { return planner_.next_index() >= config_.episodes && !current_; }
  // The current episode's plan: the next one of the run, or the one being re-run.
  const EpisodePlan& plan();
  [[nodiscard]] std::uint32_t attempt() const { return attempt_; }

  // Judges the current attempt: `status` is physics's FINISHED (nullopt if none came in time).
  // Train: trains on it. Retry: the same plan runs again. Skip: the plan is given up (logged).
  // Throws std::runtime_error for a rejected request: re-running it cannot help.
  Verdict finish_attempt(const std::optional<EpisodeStatus>& status, const EpisodeRecorder& recorder,
                         std::uint32_t episode_id);

  // After finish_attempt returned Train or Skip: whether to publish (only when something was
  // trained since the last version) / checkpoint now.
  [[nodiscard]] bool publish_due() const;
  [[nodiscard]] bool checkpoint_due() const;

  // The trained weights as the next version; also written to checkpoints/published-v<N>.
  SnnWeightsUpdate publish();
  // The packet to re-announce after start or resume (the last published one, or the initial
  // weights as version 1 on a fresh run).
  SnnWeightsUpdate announce();
  // training_state + latest weights (atomic), log flushed; older published-v files pruned.
  void checkpoint();

  [[nodiscard]] const EpisodeRecord& last_record() const { return record_; }
  [[nodiscard]] const LearnerConfig& config() const { return config_; }
  [[nodiscard]] const snn::SnnTrainer<float>& trainer() const { return trainer_; }
  [[nodiscard]] std::uint32_t episodes_handled() const { return handled_; }  // trained or skipped
  [[nodiscard]] std::uint32_t dropped_attempts() const { return dropped_; }
  [[nodiscard]] std::uint32_t weights_version() const { return version_; }
  [[nodiscard]] const std::filesystem::path& run_dir() const { return run_dir_; }
  [[nodiscard]] std::filesystem::path checkpoint_dir() const { return run_dir_ / "checkpoints"; }
  [[nodiscard]] std::filesystem::path log_path() const { return run_dir_ / "train_log.jsonl"; }

 private:
  void write_record();
  // A checkpoint or weights file could not be written (a full disk): says what, and that the
  // previous checkpoint is still there to resume from.
  [[noreturn]] void throw_write_failure(std::string_view what, const std::exception& e) const;
  [[nodiscard]] std::string plan_identity() const;
  [[nodiscard]] std::filesystem::path published_path(std::uint32_t version) const;

  LearnerConfig config_;
  TaskConfig task_;
  std::filesystem::path run_dir_;
  snn::SnnTrainer<float> trainer_;
  EpisodePlanner planner_;
  std::optional<EpisodePlan> current_;
  std::uint32_t attempt_ = 1;
  std::uint32_t handled_ = 0;
  std::uint32_t dropped_ = 0;
  std::uint32_t version_ = 0;            // last published
  std::uint64_t published_episodes_ = 0;  // trainer episodes behind version_ (none new: nothing to publish)
  EpisodeRecord record_;
  std::ofstream log_;
};

// run_dir from the config, else $SPIKESERVO_RUN_DIR, else ./run.
std::filesystem::path resolve_run_dir(const LearnerConfig& config);

}  // namespace spikeservo::learner
