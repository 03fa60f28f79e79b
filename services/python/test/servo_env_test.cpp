#include "spikeservo/env/policy_evaluation.hpp"
#include "spikeservo/env/servo_env.hpp"
#include "spikeservo/env/vector_servo_env.hpp"

#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/harness/in_process_harness.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace spikeservo::env {
namespace {

using ::testing::HasSubstr;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same_state(const VehicleState& a, const VehicleState& b) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(same_bits(a.body.p_W[i], b.body.p_W[i])) << "step " << a.step;
    EXPECT_TRUE(same_bits(a.body.v_W[i], b.body.v_W[i])) << "step " << a.step;
    EXPECT_TRUE(same_bits(a.body.omega_B[i], b.body.omega_B[i])) << "step " << a.step;
    EXPECT_TRUE(same_bits(a.applied_v_W[i], b.applied_v_W[i])) << "step " << a.step;
  }
  EXPECT_TRUE(same_bits(a.body.q_WB.w(), b.body.q_WB.w()));
  EXPECT_EQ(a.step, b.step);
  EXPECT_EQ(a.terminal, b.terminal);
  EXPECT_EQ(a.active_source, b.active_source);
}

Eigen::Vector3d action_at(std::uint32_t k) { return {0.3 * std::cos(0.05 * k), 0.2 * std::sin(0.07 * k), -0.1}; }

EnvSetup setup(bool camera, std::vector<std::string> sets = {"env:steps=60"}) {
  return EnvSetup::load(config_dir(), sets, camera);
}

TEST(ServoEnvTest, AnEpisodeFliesTheStatesOfTheInProcessHarnessWithTheActionsAsTheExternalSource) {
  const EnvSetup s = setup(true);
  ServoEnv env(s);
  std::vector<VehicleState> states{env.reset(42).state};
  while (!env.last().done()) states.push_back(env.step(action_at(env.last().state.step)).state);

  harness::InProcessHarness h(s.world, s.services.physics, s.services.expert);
  h.add_camera(s.services.camera);
  h.set_provider(CommandSource::External, [](const VehicleState& st) {
    const Eigen::Vector3d a = action_at(st.step).cwiseMax(-Eigen::Vector3d(0.35, 0.35, 0.25)).cwiseMin(Eigen::Vector3d(0.35, 0.35, 0.25));
    return VelocityCommand{st.episode_id, st.step, CommandSource::External, a, 0.0};
  });
  const auto ref = h.run(seeded_request(1, 42, 60, s.world.task, CommandSource::External));
  ASSERT_EQ(states.size(), ref.states.size());
  for (std::size_t i = 0; i < states.size(); ++i) expect_same_state(states[i], ref.states[i]);
  EXPECT_TRUE(env.last().truncated);
  EXPECT_FALSE(env.last().terminated);
  EXPECT_EQ(env.last().outcome, EpisodeOutcome::Completed);
}

TEST(ServoEnvTest, ObservationLabelAndRewardDescribeTheNewestState) {
  const EnvSetup s = setup(false);
  ServoEnv env(s, 7);
  const EnvStep& first = env.reset();
  EXPECT_EQ(first.seed, 7U);
  EXPECT_EQ(first.reward, 0.0);
  const Eigen::Vector3d e = first.state.body.p_W - s.world.task.target_W;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(first.obs[static_cast<std::size_t>(i)], static_cast<float>(e[i]));
  EXPECT_EQ(first.obs[6], 1.0F);  // level: q_WB = identity
  expert::PidExpert expert(s.services.expert, s.world.task.target_W);
  EXPECT_EQ(first.expert_v_W, expert.command(first.state).v_W);
  const EnvStep& next = env.step(Eigen::Vector3d(0.1, 0.0, 0.0));
  EXPECT_DOUBLE_EQ(next.reward, -(next.state.body.p_W - s.world.task.target_W).norm());
  EXPECT_EQ(next.state.applied_v_W, Eigen::Vector3d(0.1, 0.0, 0.0));
  EXPECT_EQ(next.expert_v_W, expert.command(next.state).v_W);
}

TEST(ServoEnvTest, AnActionBeyondTheBoundIsClippedPerAxis) {
  const EnvSetup s = setup(false);
  ServoEnv env(s, 3);
  env.reset();
  const EnvStep& st = env.step(Eigen::Vector3d(5.0, -5.0, 0.1));
  EXPECT_EQ(st.state.applied_v_W, Eigen::Vector3d(0.35, -0.35, 0.1));
}

TEST(ServoEnvTest, ANonFiniteActionIsRefusedAndTheStepStaysOpen) {
  const EnvSetup s = setup(false);
  ServoEnv env(s, 3);
  env.reset();
  EXPECT_THROW(env.step(Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, 0)), std::invalid_argument);
  EXPECT_EQ(env.last().state.step, 0U);
  EXPECT_EQ(env.step(Eigen::Vector3d(0.1, 0, 0)).state.step, 1U);
  EXPECT_EQ(env.last().state.missed_deadlines, 0U);
}

TEST(ServoEnvTest, SteppingAnEndedEpisodeIsALogicErrorAndResetStartsTheNextSeed) {
  const EnvSetup s = setup(false, {"env:steps=3"});
  ServoEnv env(s, 100);
  EXPECT_THROW(env.step(Eigen::Vector3d::Zero()), std::logic_error);
  env.reset();
  for (int k = 0; k < 3; ++k) env.step(Eigen::Vector3d::Zero());
  EXPECT_TRUE(env.last().truncated);
  EXPECT_TRUE(std::isnan(env.last().expert_v_W.x())) << "no label for the terminal State";
  EXPECT_THROW(env.step(Eigen::Vector3d::Zero()), std::logic_error);
  EXPECT_EQ(env.reset().seed, 101U);
}

TEST(ServoEnvTest, ResetInTheMiddleOfAnEpisodeStartsAFreshOne) {
  const EnvSetup s = setup(false);
  ServoEnv a(s, 5), b(s, 5);
  a.reset();
  for (int k = 0; k < 10; ++k) a.step(Eigen::Vector3d(0.2, 0, 0));
  const EnvStep& ra = a.reset(9);
  const EnvStep& rb = b.reset(9);
  expect_same_state(ra.state, rb.state);
  for (int k = 0; k < 5; ++k) expect_same_state(a.step(action_at(k)).state, b.step(action_at(k)).state);
}

TEST(ServoEnvTest, UnknownKeysAndServicesAndAnActionBoundAbovePhysicssAreConfigErrors) {
  EXPECT_THAT([] { (void)setup(false, {"env:reward.crash=1"}); },
              ::testing::ThrowsMessage<config::ConfigError>(HasSubstr("crash")));
  EXPECT_THAT([] { (void)setup(false, {"motors:x=1"}); },
              ::testing::ThrowsMessage<config::ConfigError>(HasSubstr("'motors' is not a service")));
  EXPECT_THAT([] { (void)setup(false, {"env:action_v_max_mps=[2, 0.3, 0.3]"}); },
              ::testing::ThrowsMessage<config::ConfigError>(HasSubstr("exceeds physics's command_limits")));
}

TEST(VectorServoEnvTest, TheResultsDoNotDependOnTheNumberOfThreads) {
  const EnvSetup s = setup(false, {"env:steps=20"});
  VectorServoEnv one(s, 3, 1, 11, AutoresetMode::NextStep), three(s, 3, 3, 11, AutoresetMode::NextStep);
  one.reset();
  three.reset();
  std::vector<double> actions(9);
  for (std::uint32_t k = 0; k < 50; ++k) {
    for (std::size_t i = 0; i < 9; ++i) actions[i] = 0.1 * std::sin(0.1 * k + static_cast<double>(i));
    one.step(actions);
    three.step(actions);
    for (std::size_t i = 0; i < 3; ++i) {
      expect_same_state(one.at(i).state, three.at(i).state);
      EXPECT_EQ(one.at(i).seed, three.at(i).seed);
    }
  }
}

TEST(VectorServoEnvTest, NextStepAutoresetShowsTheNewEpisodeOneStepAfterTheEnd) {
  const EnvSetup s = setup(false, {"env:steps=4"});
  VectorServoEnv v(s, 2, 2, 50, AutoresetMode::NextStep);
  v.reset();
  EXPECT_EQ(v.at(0).seed, 50U);
  EXPECT_EQ(v.at(1).seed, 51U);
  const std::vector<double> a(6, 0.05);
  for (int k = 0; k < 4; ++k) v.step(a);
  EXPECT_TRUE(v.at(0).truncated);
  EXPECT_TRUE(v.at(0).state.terminal);
  v.step(a);
  EXPECT_FALSE(v.at(0).done());
  EXPECT_EQ(v.at(0).reward, 0.0);
  EXPECT_EQ(v.at(0).state.step, 0U);
  EXPECT_EQ(v.at(0).seed, 52U) << "environment i's j-th seed is s + i + j n";
  EXPECT_EQ(v.at(1).seed, 53U);
}

TEST(VectorServoEnvTest, SameStepAutoresetKeepsTheEndedEpisodesLastStep) {
  const EnvSetup s = setup(false, {"env:steps=4"});
  VectorServoEnv v(s, 1, 1, 50, AutoresetMode::SameStep);
  v.reset();
  const std::vector<double> a(3, 0.05);
  for (int k = 0; k < 4; ++k) v.step(a);
  EXPECT_TRUE(v.at(0).truncated);
  EXPECT_EQ(v.at(0).state.step, 0U) << "already the next episode's first State";
  ASSERT_TRUE(v.final_step(0).has_value());
  EXPECT_TRUE(v.final_step(0)->state.terminal);
  EXPECT_EQ(v.final_step(0)->state.step, 4U);
}

TEST(VectorServoEnvTest, ANonFiniteActionStepsNoEnvironment) {
  const EnvSetup s = setup(false);
  VectorServoEnv v(s, 2, 2, 1, AutoresetMode::NextStep);
  v.reset();
  std::vector<double> a(6, 0.1);
  a[4] = std::numeric_limits<double>::infinity();
  EXPECT_THAT([&] { v.step(a); }, ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("actions[1]")));
  EXPECT_EQ(v.at(0).state.step, 0U);
  EXPECT_EQ(v.at(1).state.step, 0U);
}

// A policy that sends the expert's own command flies the expert's trajectory: both columns of the
// summary agree, run for run.
TEST(PolicyEvaluationTest, APolicyThatCopiesTheExpertScoresExactlyAsTheExpert) {
  const EnvSetup s = setup(true);
  VectorServoEnv fleet(s, 2, 2, 0, AutoresetMode::Disabled);
  PolicyCallbacks cb;
  std::size_t started = 0;
  cb.run_started = [&](std::size_t) { ++started; };
  cb.act = [&](std::span<const std::size_t> envs, std::span<const float>, std::span<double> actions,
               std::span<PolicyTelemetry> telemetry) {
    telemetry[0].mean_rate = 0.1F;  // reported for the first asking environment only
    telemetry[0].spike_count = 102;
    for (std::size_t k = 0; k < envs.size(); ++k) {
      const Eigen::Vector3d& label = fleet.env(envs[k]).last().expert_v_W;
      for (int j = 0; j < 3; ++j) actions[3 * k + static_cast<std::size_t>(j)] = label[j];
    }
  };
  const auto summary = evaluate_policy(fleet, {3, 1000, 80}, cb);
  EXPECT_EQ(started, 3U);
  ASSERT_TRUE(summary.contains("snn"));
  EXPECT_EQ(summary["snn"]["runs"], 3);
  EXPECT_EQ(summary["expert"]["final_error_m"], summary["snn"]["final_error_m"]);
  EXPECT_EQ(summary["expert"]["jerk_mean_mps"], summary["snn"]["jerk_mean_mps"]);
  EXPECT_FALSE(summary["expert"].contains("mean_rate"));
  ASSERT_TRUE(summary["snn"].contains("mean_rate")) << "the policy's telemetry is recorded";
  EXPECT_NEAR(summary["snn"]["mean_rate"]["mean"].get<double>(), 0.1, 1e-6);
  for (std::size_t i = 0; i < 6; i += 2) {
    EXPECT_EQ(summary["runs"][i]["final_error_m"], summary["runs"][i + 1]["final_error_m"]) << i;
    EXPECT_EQ(summary["runs"][i]["missing_samples"], 0);
    EXPECT_EQ(summary["runs"][i + 1]["missing_samples"], 0);
  }
}

}  // namespace
}  // namespace spikeservo::env
