#include "spikeservo/evaluator/eval_recording.hpp"

#include "spikeservo/camera/frame_annotation.hpp"
#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/rng.hpp"

#include <fmt/format.h>

namespace spikeservo::evaluator {

std::vector<EvalJob> evaluation_jobs(std::uint32_t poses, std::uint64_t seed, const TaskConfig& task) {
  std::vector<EvalJob> jobs;
  jobs.reserve(2 * static_cast<std::size_t>(poses));
  for (std::uint32_t i = 0; i < poses; ++i) {
    EvalJob j;
    j.pose_index = i;
    j.seed = derive_seed(seed, kSeedStreamEvaluation + static_cast<std::uint64_t>(i) * 1000);
    j.pose = sample_initial_pose(j.seed, task);
    for (CommandSource c : {CommandSource::Expert, CommandSource::Snn}) {
      j.controller = c;
      jobs.push_back(j);
    }
  }
  return jobs;
}

EpisodeRequest evaluation_request(const EvalJob& job, std::uint32_t episode_id, std::uint32_t steps,
                                  const TaskConfig& task, std::uint32_t weights_version) {
  EpisodeRequest r = seeded_request(episode_id, job.seed, steps, task, job.controller);
  r.pose = job.pose;
  r.snn_weights_version = weights_version;
  return r;
}

EvalRecording::EvalRecording(const EvalJob& job, std::uint32_t episode_id, std::uint32_t steps,
                             std::uint32_t frames_per_run)
    : job_(job), episode_id_(episode_id), steps_(steps), frames_per_run_(job.pose_index == 0 ? frames_per_run : 0) {
  run_.pose_index = job.pose_index;
  run_.seed = job.seed;
  run_.controller = job.controller;
  run_.p0_W = job.pose.p_W;
  run_.steps.assign(steps, EvalStep{});
  for (std::uint32_t k = 0; k < steps; ++k) run_.steps[k].step = k;
  have_state_.assign(steps, 0);
}

EvalStep* EvalRecording::at(std::uint32_t episode, std::uint32_t step) {
  if (episode != episode_id_ || step >= steps_) return nullptr;
  return &run_.steps[step];
}

void EvalRecording::add_state(const VehicleState& s) {
  if (s.terminal) return;
  if (EvalStep* e = at(s.episode_id, s.step)) {
    e->t_s = s.sim_time_s;
    e->p_W = s.body.p_W;
    e->v_W = s.body.v_W;
    e->active = s.active_source;
    e->watchdog = s.watchdog_active;
    have_state_[s.step] = 1;
  }
}

void EvalRecording::add_features(const FeatureVector& f) {
  if (EvalStep* e = at(f.episode_id, f.step)) {
    e->o = f.o;
    e->visible = f.visible;
  }
}

void EvalRecording::add_command(const VelocityCommand& c) {
  if (EvalStep* e = at(c.episode_id, c.step)) {
    if (c.source == CommandSource::Expert) e->expert_v_W = c.v_W;
    if (c.source == CommandSource::Snn) e->snn_v_W = c.v_W;
  }
}

void EvalRecording::add_telemetry(const SnnTelemetrySample& t) {
  if (EvalStep* e = at(t.episode_id, t.step)) {
    e->rate = t.mean_rate;
    e->spikes = t.spike_count;
    e->weights_version = t.weights_version;
  }
}

bool EvalRecording::wants_frame(std::uint32_t episode_id, std::uint32_t step) const {
  if (episode_id != episode_id_ || frames_.size() >= frames_per_run_) return false;
  const auto wanted = static_cast<std::uint32_t>(static_cast<std::uint64_t>(frames_.size()) * steps_ / frames_per_run_);
  return step >= wanted && (frames_.empty() || step > frames_.back().first);
}

void EvalRecording::add_frame(std::uint32_t step, cv::Mat annotated) { frames_.emplace_back(step, std::move(annotated)); }

bool EvalRecording::complete(std::uint32_t n) const {
  if (n > steps_) return false;
  for (std::uint32_t k = 0; k < n; ++k) {
    const EvalStep& s = run_.steps[k];
    if (!have_state_[k] || !s.o || !s.expert_v_W || !s.snn_v_W || !s.rate) return false;
  }
  return true;
}

EvalRun EvalRecording::finish(const EpisodeStatus& status) const {
  EvalRun run = run_;
  run.status = status;
  run.steps.resize(std::min(status.steps_completed, steps_));
  return run;
}

cv::Mat annotated_frame(const cv::Mat& grey, std::uint32_t episode_id, std::uint32_t step, bool visible,
                        const std::array<float, 8>& corners_px) {
  camera::FrameMarks marks;
  marks.visible = visible;
  marks.corners_px = corners_px;
  marks.label = fmt::format("episode {} step {}: marker {}", episode_id, step, visible ? "seen" : "lost");
  return camera::annotate_frame(grey, marks);
}

}  // namespace spikeservo::evaluator
