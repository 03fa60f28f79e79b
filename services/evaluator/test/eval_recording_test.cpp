#include "spikeservo/evaluator/eval_recording.hpp"

#include <gtest/gtest.h>

namespace spikeservo::evaluator {
namespace {

EvalJob job(std::uint32_t pose_index = 0) {
  EvalJob j;
  j.pose_index = pose_index;
  j.controller = CommandSource::Snn;
  return j;
}

void add_step(EvalRecording& r, std::uint32_t id, std::uint32_t k, bool telemetry = true) {
  VehicleState s;
  s.episode_id = id;
  s.step = k;
  s.sim_time_s = 0.01 * k;
  r.add_state(s);
  FeatureVector f;
  f.episode_id = id;
  f.step = k;
  r.add_features(f);
  for (CommandSource c : {CommandSource::Expert, CommandSource::Snn}) {
    VelocityCommand cmd;
    cmd.episode_id = id;
    cmd.step = k;
    cmd.source = c;
    r.add_command(cmd);
  }
  if (telemetry) {
    SnnTelemetrySample t;
    t.episode_id = id;
    t.step = k;
    t.weights_version = 7;
    r.add_telemetry(t);
  }
}

TEST(EvaluationJobs, EachPoseIsFlownByTheExpertThenTheSnnFromTheSameSeededPose) {
  const TaskConfig task;
  const auto jobs = evaluation_jobs(3, 1000, task);
  ASSERT_EQ(jobs.size(), 6U);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(jobs[2 * i].controller, CommandSource::Expert);
    EXPECT_EQ(jobs[2 * i + 1].controller, CommandSource::Snn);
    EXPECT_EQ(jobs[2 * i].seed, jobs[2 * i + 1].seed);
    EXPECT_EQ(jobs[2 * i].pose.p_W, jobs[2 * i + 1].pose.p_W);
    EXPECT_EQ(jobs[2 * i].pose_index, i);
  }
  EXPECT_NE(jobs[0].seed, jobs[2].seed);
  const EpisodeRequest r = evaluation_request(jobs[1], 42, 100, task, 7);
  EXPECT_EQ(r.episode_id, 42U);
  EXPECT_EQ(r.source, CommandSource::Snn);
  EXPECT_EQ(r.snn_weights_version, 7U) << "pinned to the evaluated weights";
  EXPECT_EQ(r.pose.p_W, jobs[1].pose.p_W);
}

TEST(EvalRecording, ARunIsCompleteOnlyWithEverySampleOfEveryStepAndIgnoresOtherEpisodes) {
  EvalRecording r(job(), 5, 4, 0);
  add_step(r, 5, 0);
  add_step(r, 5, 1);
  add_step(r, 6, 2);  // another episode
  add_step(r, 5, 9);  // out of range
  EXPECT_TRUE(r.complete(2));
  EXPECT_FALSE(r.complete(3));
  add_step(r, 5, 2, /*telemetry=*/false);
  EXPECT_FALSE(r.complete(3)) << "the SNN's telemetry of step 2 is missing";
  SnnTelemetrySample t;
  t.episode_id = 5;
  t.step = 2;
  r.add_telemetry(t);
  EXPECT_TRUE(r.complete(3));
  EXPECT_FALSE(r.complete(5)) << "more steps than the run has";
  EpisodeStatus st;
  st.steps_completed = 3;
  const EvalRun run = r.finish(st);
  ASSERT_EQ(run.steps.size(), 3U);
  EXPECT_DOUBLE_EQ(run.steps[1].t_s, 0.01);
  EXPECT_EQ(run.steps[0].weights_version, 7U);
}

TEST(EvalRecording, FramesAreKeptFromPoseZeroOnlySpreadOverTheRun) {
  EvalRecording r(job(0), 5, 100, 4);
  std::vector<std::uint32_t> kept;
  for (std::uint32_t k = 0; k < 100; k += 3) {
    if (r.wants_frame(5, k)) {
      r.add_frame(k, cv::Mat());
      kept.push_back(k);
    }
  }
  EXPECT_EQ(kept, (std::vector<std::uint32_t>{0, 27, 51, 75}));
  EXPECT_FALSE(r.wants_frame(6, 99));
  EvalRecording other(job(1), 5, 100, 4);
  EXPECT_FALSE(other.wants_frame(5, 0));
}

}  // namespace
}  // namespace spikeservo::evaluator
