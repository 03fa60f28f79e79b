#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/harness/in_process_harness.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace spikeservo::harness {
namespace {

class HarnessTest : public ::testing::Test {
 protected:
  EpisodeRequest request(const InitialPose& pose, std::uint32_t steps = 600, std::uint32_t id = 1) const {
    EpisodeRequest r;
    r.episode_id = id;
    r.pose = pose;
    r.num_steps = steps;
    r.source = CommandSource::Expert;
    return r;
  }
  WorldConfig world_;
  physics::PhysicsConfig physics_;
  expert::ExpertConfig expert_;
};

// The expert's tuning target: from the paper's initial-pose box it reaches 5 cm of p* well within
// 600 steps, and never touches the board. Corners of the box are the hardest starts.
TEST_F(HarnessTest, ExpertReachesTheTargetFromTheCornersAndRandomPosesOfThePaperBox) {
  InProcessHarness h(world_, physics_, expert_);
  std::vector<InitialPose> poses;
  for (double x : {-2.0, 0.0})
    for (double y : {-1.0, 1.0})
      for (double z : {0.75, 0.95}) poses.push_back(InitialPose{{x, y, z}, 0.0});
  for (std::uint64_t seed = 1; seed <= 12; ++seed) poses.push_back(sample_initial_pose(seed, world_.task));
  const Eigen::Vector3d target = world_.task.target_W;
  for (const auto& pose : poses) {
    const EpisodeRecord rec = h.run(request(pose));
    ASSERT_EQ(rec.status.outcome, EpisodeOutcome::Completed) << rec.status.reason;
    int first_within = -1;
    double max_x = -1e9;
    for (const auto& s : rec.states) {
      const double err = (s.body.p_W - target).norm();
      if (first_within < 0 && err < 0.05) first_within = static_cast<int>(s.step);
      max_x = std::max(max_x, s.body.p_W.x());
    }
    EXPECT_LT(final_error_m(rec.status, target), 0.05) << pose.p_W.transpose();
    EXPECT_GE(first_within, 0) << pose.p_W.transpose();
    EXPECT_LT(first_within, 450) << "should arrive well within 600 steps from " << pose.p_W.transpose();
    // Overshoot toward the board: stays at least 5 cm clear of contact.
    EXPECT_LT(max_x, world_.marker.center_W.x() - physics_.vehicle.collision_radius_m - 0.05);
  }
}

TEST_F(HarnessTest, RunsAreBitIdenticalForTheSameRequest) {
  InProcessHarness a(world_, physics_, expert_), b(world_, physics_, expert_);
  const EpisodeRequest r = request(sample_initial_pose(7, world_.task), 200, 3);
  b.run(request(sample_initial_pose(8, world_.task), 100, 2));  // unrelated history
  const auto ra = a.run(r), rb = b.run(r);
  ASSERT_EQ(ra.states.size(), rb.states.size());
  for (std::size_t i = 0; i < ra.states.size(); ++i) {
    ASSERT_EQ(ra.states[i].body.p_W, rb.states[i].body.p_W) << i;
    ASSERT_EQ(ra.states[i].body.q_WB.coeffs(), rb.states[i].body.q_WB.coeffs()) << i;
  }
}

TEST_F(HarnessTest, ASourceWithoutAProviderRunsOnTheWatchdog) {
  InProcessHarness h(world_, physics_, expert_);
  EpisodeRequest r = request({{0, 0, 1}, 0}, 20);
  r.source = CommandSource::Snn;
  const auto rec = h.run(r);
  EXPECT_EQ(rec.status.missed_deadlines, 20U);
  EXPECT_EQ(rec.status.outcome, EpisodeOutcome::Completed);
}

TEST_F(HarnessTest, ScheduledSwitchHandsOverToTheProviderAtExactlyThatStep) {
  InProcessHarness h(world_, physics_, expert_);
  h.set_provider(CommandSource::External, [](const VehicleState& s) {
    return VelocityCommand{s.episode_id, s.step, CommandSource::External, {0.0, 0.1, 0.0}, 0.0};
  });
  const SourceSelect sel{CommandSource::External, 0, 10, "test"};
  const auto rec = h.run(request({{-1, 0, 0.8}, 0}, 30), std::span(&sel, 1));
  for (const auto& s : rec.states) {
    if (s.terminal) continue;
    EXPECT_EQ(s.active_source, s.step < 10 ? CommandSource::Expert : CommandSource::External) << s.step;
    if (s.step == 11) {
      EXPECT_EQ(s.applied_v_W, Eigen::Vector3d(0, 0.1, 0));
    }
  }
}

// Step by step, a command given after State(k) was seen flies the episode run() flies with the
// same commands from a provider.
TEST_F(HarnessTest, AnsweringEachOpenStepByHandGivesTheEpisodeOfRunWithAProvider) {
  auto command = [](const VehicleState& s) {
    return VelocityCommand{s.episode_id, s.step, CommandSource::External, {0.2, -0.1 * std::sin(0.1 * s.step), 0.05},
                           0.0};
  };
  EpisodeRequest r = request(sample_initial_pose(3, world_.task), 50, 9);
  r.source = CommandSource::External;
  InProcessHarness by_hand(world_, physics_, expert_);
  by_hand.start(r);
  std::vector<VehicleState> states;
  while (by_hand.step_open()) {
    states.push_back(by_hand.open_step().state);
    EXPECT_EQ(by_hand.open_step().expert.step, by_hand.open_step().state.step) << "the label is for the open State";
    by_hand.answer(command(by_hand.open_step().state));
    by_hand.advance();
  }
  const EpisodeRecord done = by_hand.finish();
  EXPECT_EQ(done.status.outcome, EpisodeOutcome::Completed);
  EXPECT_EQ(done.status.missed_deadlines, 0U);

  InProcessHarness provided(world_, physics_, expert_);
  provided.set_provider(CommandSource::External, command);
  const EpisodeRecord ref = provided.run(r);
  ASSERT_EQ(states.size() + 1, ref.states.size());
  for (std::size_t k = 0; k < states.size(); ++k) {
    EXPECT_EQ(std::memcmp(states[k].body.p_W.data(), ref.states[k].body.p_W.data(), 3 * sizeof(double)), 0) << k;
  }
  EXPECT_EQ(done.states.back().body.p_W, ref.states.back().body.p_W);
}

// A source that throws mid-episode ends that episode (aborted, nothing left open), and the next
// run starts clean.
TEST_F(HarnessTest, AFailureMidEpisodeDropsItAndTheNextRunIsUnaffected) {
  InProcessHarness h(world_, physics_, expert_);
  h.set_script(CommandSource::External, [](const VehicleState& s) -> std::vector<VelocityCommand> {
    if (s.step == 5) throw std::runtime_error("controller failed");
    return {VelocityCommand{s.episode_id, s.step, CommandSource::External, {0.1, 0, 0}, 0.0}};
  });
  EpisodeRequest r = request(sample_initial_pose(4, world_.task), 20, 11);
  r.source = CommandSource::External;
  EXPECT_THROW((void)h.run(r), std::runtime_error);
  EXPECT_FALSE(h.step_open());
  EXPECT_FALSE(h.sim().running());
  EXPECT_THROW(h.advance(), std::logic_error);
  h.set_script(CommandSource::External, [](const VehicleState&) { return std::vector<VelocityCommand>{}; });
  const EpisodeRecord expert_run = h.run(request(sample_initial_pose(4, world_.task), 20, 12));
  EXPECT_EQ(expert_run.status.outcome, EpisodeOutcome::Completed);
  EXPECT_EQ(expert_run.states.size(), 21U);
}

}  // namespace
}  // namespace spikeservo::harness
