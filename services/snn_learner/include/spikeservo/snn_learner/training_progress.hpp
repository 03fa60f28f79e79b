#pragma once
// The progress of a training run as its drivers (the DDS node, the in-process run) show it: one
// line per handled episode, rewritten in place on a terminal (at most 4 times a second) and
// printed every 5 % otherwise.

#include "spikeservo/snn_learner/learner_config.hpp"
#include "spikeservo/snn_learner/progress_line.hpp"
#include "spikeservo/snn_learner/snn_learner.hpp"

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace spikeservo::learner {

// The lines every driver prints at the start and at the end of a run (tools parse the last:
// tests/bench/workers_scaling.sh reads "attempts dropped) in <s> s").
std::string training_start_line(const LearnerConfig& config, const SnnLearner& learner);
std::string training_end_line(const SnnLearner& learner, double elapsed_s);
std::string training_stopped_line(const SnnLearner& learner);

class TrainingProgress {
 public:
  // From episode `first` (a resumed run's) to the end of the run; the clock starts now.
  TrainingProgress(const LearnerConfig& config, std::uint32_t first, std::FILE* out, bool tty);

  // After each handled episode (trained or skipped).
  void handled(const EpisodeRecord& r);
  // Ends the line on a terminal.
  void finish();

  // "episode 12/1000 ETA 6m02s loss 0.0123  rate 0.210  err 0.12 m" (for status lines).
  [[nodiscard]] std::string detail(const EpisodeRecord& r) const;
  [[nodiscard]] const Progress& progress() const { return p_; }

 private:
  [[nodiscard]] static std::string extra(const EpisodeRecord& r);

  Progress p_;
  std::chrono::steady_clock::time_point t0_;
  std::chrono::steady_clock::time_point last_shown_{};
  std::FILE* out_;
  bool tty_;
};

}  // namespace spikeservo::learner
