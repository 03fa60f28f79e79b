// The lockstep rules, through a scripted port: what each kind of command does to a step, the
// deadline, the watchdog's time without a command, waiting for the camera, and the ways an
// episode ends early. The node and the in-process harness drive the same stepper; the
// multi-process lockstep test runs both through one command script.

#include "spikeservo/physics/lockstep_episode.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <functional>
#include <limits>
#include <map>

namespace spikeservo::physics {
namespace {

// Step k's samples: what take_command() returns, in order, and how many waits before the deadline.
struct StepScript {
  std::vector<VelocityCommand> commands;       // there at once
  std::vector<VelocityCommand> after_a_wait;   // arrive after the first wait
  bool features = true;                        // Features(k) arrives (with the first batch)
};

class ScriptedPort final : public LockstepPort {
 public:
  explicit ScriptedPort(std::function<StepScript(const VehicleState&)> script) : script_(std::move(script)) {}

  bool at_boundary(PhysicsSim& sim) override {
    if (preempt_at_ && sim.step() == *preempt_at_) {
      sim.abort("preempted by episode 99");
      return false;
    }
    return true;
  }
  void publish(const VehicleState& state) override {
    states.push_back(state);
    const StepScript s = script_(state);
    queue_.assign(s.commands.begin(), s.commands.end());
    later_ = s.after_a_wait;
    features_ = s.features;
    waited_ = false;
  }
  std::optional<VelocityCommand> take_command() override {
    if (queue_.empty()) return std::nullopt;
    VelocityCommand c = queue_.front();
    queue_.pop_front();
    return c;
  }
  bool features_arrived(std::uint32_t, std::uint32_t) override { return features_; }
  bool wait_for_samples() override {
    ++waits;
    if (waited_) return false;  // the deadline
    waited_ = true;
    queue_.insert(queue_.end(), later_.begin(), later_.end());
    later_.clear();
    return true;
  }
  [[nodiscard]] bool stop_requested() const override { return stop_at_ && !states.empty() && states.back().step >= *stop_at_; }

  std::vector<VehicleState> states;
  int waits = 0;
  std::optional<std::uint32_t> preempt_at_, stop_at_;

 private:
  std::function<StepScript(const VehicleState&)> script_;
  std::deque<VelocityCommand> queue_;
  std::vector<VelocityCommand> later_;
  bool features_ = true;
  bool waited_ = false;
};

class LockstepEpisodeTest : public ::testing::Test {
 protected:
  EpisodeRequest request(std::uint32_t steps, CommandSource source = CommandSource::External) const {
    EpisodeRequest r;
    r.episode_id = 7;
    r.seed = 3;
    r.pose.p_W = {-1.0, 0.0, 0.9};
    r.num_steps = steps;
    r.source = source;
    return r;
  }
  static VelocityCommand cmd(std::uint32_t episode, std::uint32_t step, CommandSource source, double vx = 0.1) {
    return {episode, step, source, {vx, 0.0, 0.0}, 0.0};
  }
  LockstepCounters run(ScriptedPort& port, std::uint32_t steps, bool await = false,
                       CommandSource source = CommandSource::External) {
    sim_.start(request(steps, source));
    return LockstepEpisode(sim_, await, 1.0).run(port);
  }
  WorldConfig world_;
  PhysicsConfig cfg_;
  PhysicsSim sim_{world_, cfg_};
};

constexpr auto kExt = CommandSource::External;

StepScript answered_by(VelocityCommand c) {
  StepScript s;
  s.commands = {c};
  return s;
}

TEST_F(LockstepEpisodeTest, OnlyTheActiveSourcesCommandForTheOpenStepIsAppliedTheRestIsIgnored) {
  ScriptedPort port([&](const VehicleState& s) {
    const std::uint32_t k = s.step;
    StepScript sc;
    sc.commands = {cmd(7, k == 0 ? 0 : k - 1, kExt, 0.3),     // stale (at step 0: the answer itself)
                   cmd(7, k + 1, kExt, 0.3),                  // early
                   cmd(8, k, kExt, 0.3),                      // another episode
                   cmd(7, k, CommandSource::Expert, 0.3),     // another source
                   cmd(7, k, kExt, 0.1)};                     // the answer
    if (k == 0) sc.commands.erase(sc.commands.begin());
    return sc;
  });
  const LockstepCounters c = run(port, 5);
  EXPECT_EQ(sim_.finish_status().outcome, EpisodeOutcome::Completed);
  EXPECT_EQ(sim_.finish_status().missed_deadlines, 0U);
  EXPECT_EQ(sim_.finish_status().rejected_commands, 0U);
  EXPECT_EQ(c.ignored_commands, 3U + 4U * 4U);
  EXPECT_EQ(port.waits, 0) << "every step had its answer at once";
  for (std::size_t k = 1; k < port.states.size(); ++k) {
    EXPECT_EQ(port.states[k].applied_source, kExt) << k;
    EXPECT_EQ(port.states[k].applied_v_W.x(), 0.1) << "only the answer for the open step is applied, step " << k;
  }
}

TEST_F(LockstepEpisodeTest, AnAnswerThatArrivesBeforeTheDeadlineIsWaitedFor) {
  ScriptedPort port([&](const VehicleState& s) {
    StepScript sc;
    sc.after_a_wait = {cmd(7, s.step, kExt)};
    return sc;
  });
  run(port, 4);
  EXPECT_EQ(sim_.finish_status().missed_deadlines, 0U);
  EXPECT_EQ(port.waits, 4);
}

TEST_F(LockstepEpisodeTest, AnInvalidCommandFromTheActiveSourceIsRejectedAtOnceAndTheWatchdogFliesTheStep) {
  ScriptedPort port([&](const VehicleState& s) {
    StepScript sc;
    VelocityCommand c = cmd(7, s.step, kExt);
    if (s.step == 1) c.v_W.x() = std::numeric_limits<double>::quiet_NaN();
    if (s.step == 2) c.v_W.x() = 50.0;  // beyond command_limits
    sc.commands = {c, cmd(7, s.step, kExt, 0.2)};  // a second answer cannot undo a rejection
    return sc;
  });
  run(port, 5);
  EXPECT_EQ(sim_.finish_status().rejected_commands, 2U);
  EXPECT_EQ(sim_.finish_status().missed_deadlines, 0U) << "a rejection is not a missed deadline";
  EXPECT_EQ(port.waits, 0) << "a rejection does not wait for the deadline";
  EXPECT_TRUE(port.states[2].watchdog_active);
  EXPECT_TRUE(port.states[3].watchdog_active);
  EXPECT_EQ(port.states[2].applied_source, CommandSource::None);
  EXPECT_FALSE(port.states[4].watchdog_active);
  EXPECT_EQ(port.states[4].applied_v_W.x(), 0.1);
}

TEST_F(LockstepEpisodeTest, WithoutAnAnswerEveryStepMissesItsDeadlineAndTheWatchdogTimeGrows) {
  cfg_.lockstep.motors_off_after_s = 0.1;  // 2.5 control periods without a command
  cfg_.lockstep.source_lost_after_missed_steps = 0;
  ScriptedPort port([&](const VehicleState& s) {
    StepScript sc;
    if (s.step == 5) sc.commands = {cmd(7, 5, kExt)};  // one answer resets the count
    return sc;
  });
  run(port, 10);
  EXPECT_EQ(sim_.finish_status().missed_deadlines, 9U);
  auto motors_off = [&](std::size_t k) {
    for (double pwm : port.states[k].motor_pwm) {
      if (pwm != 0.0) return false;
    }
    return true;
  };
  // Steps 0, 1 missed: 0.04, 0.08 s; step 2: 0.12 s >= 0.1 s, the motors stop from there.
  EXPECT_FALSE(motors_off(2));
  EXPECT_TRUE(motors_off(3));
  EXPECT_TRUE(motors_off(5));
  EXPECT_FALSE(motors_off(6)) << "step 5 was answered";
  EXPECT_FALSE(motors_off(8)) << "steps 6, 7 missed again: 0.08 s";
  EXPECT_TRUE(motors_off(9));
}

TEST_F(LockstepEpisodeTest, SoManyMissedStepsInARowEndTheEpisodeAsSourceLost) {
  cfg_.lockstep.source_lost_after_missed_steps = 3;
  ScriptedPort port([&](const VehicleState&) { return StepScript{}; });
  run(port, 50);
  EXPECT_EQ(sim_.finish_status().outcome, EpisodeOutcome::SourceLost);
  EXPECT_EQ(sim_.finish_status().steps_completed, 3U);
}

TEST_F(LockstepEpisodeTest, WaitingForTheCameraTheStepFliesItsCommandWhenFeaturesDoNotCome) {
  ScriptedPort port([&](const VehicleState& s) {
    StepScript sc;
    sc.commands = {cmd(7, s.step, kExt), cmd(7, s.step, CommandSource::Expert)};
    sc.after_a_wait = {cmd(7, s.step, CommandSource::Snn)};
    sc.features = s.step != 2;
    return sc;
  });
  const LockstepCounters c = run(port, 4, /*await=*/true);
  EXPECT_EQ(c.late_features, 1U);
  EXPECT_EQ(sim_.finish_status().missed_deadlines, 0U);
  EXPECT_EQ(port.states[3].applied_source, kExt) << "step 2 flew its command without the camera";
  EXPECT_EQ(c.ignored_commands, 2U) << "the other sources' answers to step 2 are drained while it waits for the camera";
  EXPECT_EQ(port.waits, 2) << "only step 2 waited, until its deadline";
}

TEST_F(LockstepEpisodeTest, ABoundaryThatEndsTheEpisodeAbortsItAndShutdownAbortsAStepWithoutAnAnswer) {
  ScriptedPort preempted([&](const VehicleState& s) { return answered_by(cmd(7, s.step, kExt)); });
  preempted.preempt_at_ = 3;
  run(preempted, 10);
  EXPECT_EQ(sim_.finish_status().outcome, EpisodeOutcome::Aborted);
  EXPECT_EQ(sim_.finish_status().reason, "preempted by episode 99");
  EXPECT_EQ(sim_.finish_status().steps_completed, 3U);

  ScriptedPort stopped([&](const VehicleState& s) { return s.step < 2 ? answered_by(cmd(7, s.step, kExt)) : StepScript{}; });
  stopped.stop_at_ = 2;
  run(stopped, 10);
  EXPECT_EQ(sim_.finish_status().outcome, EpisodeOutcome::Aborted);
  EXPECT_EQ(sim_.finish_status().reason, "shutdown requested");
  EXPECT_EQ(sim_.finish_status().steps_completed, 2U);
}

}  // namespace
}  // namespace spikeservo::physics
