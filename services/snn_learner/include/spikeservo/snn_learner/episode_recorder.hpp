#pragma once
// Collects one episode's training data as it streams in: Features(k) from the camera and the
// expert's Command(k) for every step k. Samples of other episodes, other sources and duplicates
// are counted and ignored, and so are observations outside the camera's range and commands that
// are not finite or faster than kMaxLabelSpeed_mps: one NaN or 1e30 trained on would turn every
// weight NaN, and a later genuine sample for that step is still taken. Whether every step arrived is checked against the step count physics
// reports at the end; an incomplete episode is never handed to the trainer.

#include "spikeservo/common/types.hpp"
#include "spikeservo/snn/snn_config.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace spikeservo::learner {

// Far above any Crazyflie command (the expert's limit is 1 m/s) and far below the float overflow of
// the squared behavioural-cloning error.
inline constexpr double kMaxLabelSpeed_mps = 100.0;

class EpisodeRecorder {
 public:
  using ObsSeq = Eigen::Matrix<float, snn::kObsDim, Eigen::Dynamic>;
  using CmdSeq = Eigen::Matrix<float, snn::kCmdDim, Eigen::Dynamic>;

  // Sizes the buffers for `capacity` steps once; begin() then never allocates up to it.
  explicit EpisodeRecorder(std::uint32_t capacity = 600);

  void begin(std::uint32_t episode_id, std::uint32_t num_steps);
  // False when the sample was ignored (another episode, a step out of range, a duplicate, an
  // observation outside the camera's range, a non-finite or implausibly fast velocity).
  bool add_features(const FeatureVector& f);
  bool add_command(const VelocityCommand& c);  // only the expert's commands are labels

  // Why steps [0, steps) are not all there ("missing Features for 3 steps (first: 17)..."), or
  // nullopt when they are.
  [[nodiscard]] std::optional<std::string> missing(std::uint32_t steps) const;
  // The same check without building the explanation (polled while the last samples arrive).
  [[nodiscard]] bool complete(std::uint32_t steps) const;

  // Columns 0..steps-1 (call after complete(steps)).
  [[nodiscard]] Eigen::Ref<const ObsSeq> observations(std::uint32_t steps) const { return obs_.leftCols(steps); }
  [[nodiscard]] Eigen::Ref<const CmdSeq> targets(std::uint32_t steps) const { return cmd_.leftCols(steps); }

  // Over steps [0, steps): the fraction without a marker detection, and the camera's summed
  // per-frame compute time [s].
  [[nodiscard]] double marker_lost_fraction(std::uint32_t steps) const;
  [[nodiscard]] double camera_time_s(std::uint32_t steps) const;

  [[nodiscard]] std::uint32_t episode_id() const { return episode_id_; }
  [[nodiscard]] std::uint32_t num_steps() const { return num_steps_; }
  [[nodiscard]] std::uint64_t ignored() const { return ignored_; }

 private:
  std::uint32_t episode_id_ = 0;
  std::uint32_t num_steps_ = 0;
  ObsSeq obs_;
  CmdSeq cmd_;
  std::vector<std::uint8_t> have_features_, have_command_, visible_;
  std::vector<double> camera_s_;
  std::uint64_t ignored_ = 0;
};

}  // namespace spikeservo::learner
