#pragma once
// What an evaluation flies and how one run is recorded, for every driver (over DDS with N
// workers, in process): the runs, in order (pose i flown by the expert, then by the SNN, from the
// same seeded pose), and the recording of one run from the samples its episode produced.

#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/evaluator/eval_metrics.hpp"

#include <opencv2/core.hpp>

#include <cstdint>
#include <utility>
#include <vector>

namespace spikeservo::evaluator {

// Stream tag of evaluation poses (common/initial_pose.hpp lists the others).
inline constexpr std::uint64_t kSeedStreamEvaluation = 201;

struct EvalJob {
  std::uint32_t pose_index = 0;
  std::uint64_t seed = 0;  // held-out: derive_seed(evaluation seed, 201 + 1000 i)
  InitialPose pose;        // drawn from `seed`
  CommandSource controller = CommandSource::Expert;
};

// 2 x poses runs: pose 0 expert, pose 0 SNN, pose 1 expert, ...
std::vector<EvalJob> evaluation_jobs(std::uint32_t poses, std::uint64_t seed, const TaskConfig& task);

// The request of a run: the job's pose and controller, pinned to the evaluated weights version
// (the SNN flies that version or nothing, whatever else snn_inference holds).
EpisodeRequest evaluation_request(const EvalJob& job, std::uint32_t episode_id, std::uint32_t steps,
                                  const TaskConfig& task, std::uint32_t weights_version);

using EvalFrames = std::vector<std::pair<std::uint32_t, cv::Mat>>;  // (step, annotated frame)

// One run being recorded. Samples of other episodes or out of range are ignored. A run is complete
// only when every step has its State, Features, both controllers' commands and the SNN's
// telemetry: both controllers answer every step whichever flies (the other in the shadow), and a
// shadow answer still in flight at the end would otherwise make the recorded run depend on timing.
class EvalRecording {
 public:
  // `frames_per_run` camera frames are kept from pose 0's runs, spread over the run.
  EvalRecording(const EvalJob& job, std::uint32_t episode_id, std::uint32_t steps, std::uint32_t frames_per_run);

  void add_state(const VehicleState& s);
  void add_features(const FeatureVector& f);
  void add_command(const VelocityCommand& c);
  void add_telemetry(const SnnTelemetrySample& t);
  // Whether the frame of (episode, step) is one to keep: the j-th kept is the first at or after
  // step j * steps / frames_per_run.
  [[nodiscard]] bool wants_frame(std::uint32_t episode_id, std::uint32_t step) const;
  void add_frame(std::uint32_t step, cv::Mat annotated);

  [[nodiscard]] bool complete(std::uint32_t steps_completed) const;
  // The run, cut to status.steps_completed (call once complete()).
  [[nodiscard]] EvalRun finish(const EpisodeStatus& status) const;

  [[nodiscard]] std::uint32_t episode_id() const { return episode_id_; }
  [[nodiscard]] const EvalJob& job() const { return job_; }
  [[nodiscard]] EvalFrames take_frames() { return std::move(frames_); }

 private:
  EvalStep* at(std::uint32_t episode, std::uint32_t step);

  EvalJob job_;
  std::uint32_t episode_id_;
  std::uint32_t steps_;
  std::uint32_t frames_per_run_;
  EvalRun run_;
  std::vector<std::uint8_t> have_state_;
  EvalFrames frames_;
};

// A frame readable for people: the detection drawn, labelled with its episode and step (mono8 in,
// BGR out; camera::annotate_frame).
cv::Mat annotated_frame(const cv::Mat& grey, std::uint32_t episode_id, std::uint32_t step, bool visible,
                        const std::array<float, 8>& corners_px);

}  // namespace spikeservo::evaluator
