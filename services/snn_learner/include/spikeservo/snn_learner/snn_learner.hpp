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
#include "spikeservo/snn_learner/training_scheduler.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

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
  double learning_rate = 0.0;  // Adam's rate for this episode's update (optimiser.lr_decay_*)
  double final_error_m = 0.0;
  Eigen::Vector3d final_error_W = Eigen::Vector3d::Zero();  // p_final - p*
  double marker_lost_fraction = 0.0;
  std::uint32_t missed_deadlines = 0;
  std::uint32_t weights_version = 0;  // the version this episode flew (pinned: docs/training.md)
  std::string worker;                 // the worker namespace that flew it; not logged when empty
  double wall_time_s = 0.0;           // physics's episode wall time
  double physics_time_s = 0.0;        // of which integrating
  double camera_time_s = 0.0;         // the camera's summed per-frame compute
  double train_time_s = 0.0;          // forward + BPTT + Adam

  [[nodiscard]] nlohmann::json to_json() const;
};

enum class Verdict { Train, Retry, Skip };

// What a worker brings back from one attempt at a plan.
struct Attempt {
  std::uint32_t index = 0;            // the plan's index
  std::uint32_t episode_id = 0;       // the id it flew under
  std::uint32_t weights_version = 0;  // the SnnWeights version it was pinned to
  std::string worker;                 // the namespace of the worker that flew it (empty: none)
  std::optional<EpisodeStatus> status;  // physics's FINISHED; nullopt if none came in time
  EpisodeRecorder recorder;             // its samples
};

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

  [[nodiscard]] bool done() const { return handled_ >= config_.episodes; }

  // N workers (config `workers`; training_scheduler.hpp has the rules). A free worker asks for
  // the next assignment (nullopt: none until an earlier episode is handled), flies plan_at(index)
  // pinned to its weights version, and reports it finished, or lost with its worker (the plan
  // runs again elsewhere, not counted as an attempt). judge_next() then judges and trains the
  // results in index order; after a Train or Skip, publish and checkpoint as publish_due() and
  // checkpoint_due() say, before the next call.
  std::optional<Assignment> next_assignment();
  const EpisodePlan& plan_at(std::uint32_t index);
  [[nodiscard]] std::uint32_t attempt_of(std::uint32_t index) const;
  void attempt_finished(Attempt a);
  void attempt_lost(std::uint32_t index);
  // The next result in index order, judged (and trained on) if it is in. Throws
  // std::runtime_error for a rejected request: re-running it cannot help.
  std::optional<Verdict> judge_next();

  // One worker, one attempt at a time (the serial loop): the current episode's plan, the next
  // one of the run or the one being re-run; and its verdict.
  const EpisodePlan& plan();
  [[nodiscard]] std::uint32_t attempt() const { return attempt_of(current_ ? current_->index : handled_); }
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
  // A version a plan is still pinned to, re-read from checkpoints/ (snn_inference may not have
  // it any more after a restart). Throws std::runtime_error if it is not kept.
  SnnWeightsUpdate published(std::uint32_t version) const;
  // The versions plans can still be pinned to, oldest first, without repeats (the newest among them).
  [[nodiscard]] std::vector<std::uint32_t> pinnable_versions() const;
  // What to hand every worker's snn_inference at the start of a run, in order: each version a
  // plan can still be pinned to (after a resume they may have none), then announce()'s packet,
  // which the latched topic keeps.
  std::vector<SnnWeightsUpdate> announcements();

  // The one rule for what follows a result, for every driver (DDS node, in-process): judges the
  // results that are in, in index order; after each Train or Skip it publishes and checkpoints as
  // due (the checkpoint first: a learner dying between the two re-announces the version the
  // checkpoint names), hands the new weights to `deliver` and calls `handled`. Returns how many
  // episodes were handled.
  std::uint32_t train_ready(const std::function<void(const SnnWeightsUpdate&)>& deliver,
                            const std::function<void(const EpisodeRecord&)>& handled);
  // training_state + latest weights (atomic), log flushed; published-v files no plan can still
  // be pinned to are pruned. Plans in flight are not part of it: a resumed run flies them again.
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

  // Retires the episode judged last (Train or Skip) once its publish is done, so that the
  // version pinned to plan index + workers includes it.
  void settle();
  Verdict judge(const Attempt& a);
  [[nodiscard]] std::vector<std::uint32_t> kept_versions() const;

  struct Planned {
    EpisodePlan plan;
    std::array<std::uint64_t, 4> rng_before{};  // the planner's state before drawing it
    std::uint32_t attempt = 1;
  };

  LearnerConfig config_;
  TaskConfig task_;
  std::filesystem::path run_dir_;
  snn::SnnTrainer<float> trainer_;
  EpisodePlanner planner_;
  TrainingScheduler<Attempt> scheduler_;
  std::map<std::uint32_t, Planned> plans_;  // drawn and not yet handled
  std::optional<Assignment> current_;       // the serial loop's
  bool unsettled_ = false;                  // an episode was handled and its publish may follow
  std::uint32_t handled_ = 0;               // episodes handled = the index of the first unhandled one
  std::uint32_t dropped_ = 0;
  std::uint32_t version_ = 0;            // last published
  std::uint32_t announced_ = 0;          // announced at the start of the run: what plans 0..workers-1 fly
  std::uint64_t published_episodes_ = 0;  // trainer episodes behind version_ (none new: nothing to publish)
  EpisodeRecord record_;
  std::ofstream log_;
};

// run_dir from the config, else $SPIKESERVO_RUN_DIR, else ./run.
std::filesystem::path resolve_run_dir(const LearnerConfig& config);

}  // namespace spikeservo::learner
