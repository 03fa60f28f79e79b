#include "spikeservo/physics/physics_sim.hpp"
#include "spikeservo/physics/onboard_controller.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace spikeservo::physics {
namespace {

using ::testing::HasSubstr;

class PhysicsSimTest : public ::testing::Test {
 protected:
  EpisodeRequest request(Eigen::Vector3d p0, std::uint32_t steps, std::uint32_t id = 1) const {
    EpisodeRequest r;
    r.episode_id = id;
    r.pose.p_W = p0;
    r.num_steps = steps;
    r.source = CommandSource::Expert;
    return r;
  }
  VelocityCommand command(const PhysicsSim& sim, Eigen::Vector3d v, CommandSource src = CommandSource::Expert) const {
    return VelocityCommand{sim.request().episode_id, sim.step(), src, v, 0.0};
  }
  // Runs the sim to the end with a constant world-velocity command; calls `each` on every State.
  template <class F>
  void fly(PhysicsSim& sim, const Eigen::Vector3d& v, F&& each) {
    while (sim.running()) {
      const VehicleState& s = sim.begin_step();
      each(s);
      sim.apply(command(sim, v));
    }
  }
  WorldConfig world_;
  PhysicsConfig cfg_;
};

TEST_F(PhysicsSimTest, HoverHoldsAltitudeWithinOneCentimetreForTenSeconds) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({0, 0, 1.0}, 250));  // 250 x 40 ms = 10 s
  double worst = 0.0;
  fly(sim, Eigen::Vector3d::Zero(), [&](const VehicleState& s) { worst = std::max(worst, std::abs(s.body.p_W.z() - 1.0)); });
  EXPECT_EQ(sim.finish_status().outcome, EpisodeOutcome::Completed);
  EXPECT_LT(worst, 0.01);
  EXPECT_LT((sim.state().body.p_W - Eigen::Vector3d(0, 0, 1)).norm(), 0.01);
}

TEST_F(PhysicsSimTest, ForwardVelocityStepPitchesNoseDownAndSettles) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({-1.0, 0, 1.0}, 100));  // 4 s
  double max_pitch = 0.0;
  double pitch_at_200ms = 0.0;
  fly(sim, Eigen::Vector3d(0.3, 0, 0), [&](const VehicleState& s) {
    const double pitch = euler_rpy(s.body.q_WB).y();
    max_pitch = std::max(max_pitch, pitch);
    if (s.step == 5) pitch_at_200ms = pitch;
  });
  EXPECT_GT(pitch_at_200ms, 0.02) << "nose down within 200 ms";
  EXPECT_LT(max_pitch, 20.5 * std::numbers::pi / 180.0) << "within the firmware tilt limit";
  const VehicleState& end = sim.state();
  EXPECT_NEAR(end.body.v_W.x(), 0.3, 0.02);
  EXPECT_NEAR(end.body.v_W.y(), 0.0, 0.01);
  EXPECT_NEAR(end.body.v_W.z(), 0.0, 0.01);
  EXPECT_NEAR(end.body.p_W.z(), 1.0, 0.02);
  EXPECT_LT(std::abs(euler_rpy(end.body.q_WB).y()), 0.05) << "level again once the speed is reached";
}

TEST_F(PhysicsSimTest, LateralAndVerticalStepsMoveTheRightWay) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({-1.0, 0, 1.0}, 75));
  fly(sim, Eigen::Vector3d(0, -0.25, 0.2), [](const VehicleState&) {});
  EXPECT_NEAR(sim.state().body.v_W.y(), -0.25, 0.02);
  EXPECT_NEAR(sim.state().body.v_W.z(), 0.2, 0.02);
  EXPECT_LT(sim.state().body.p_W.y(), -0.4);
  EXPECT_GT(sim.state().body.p_W.z(), 1.4);
}

TEST(QuadrotorWorldTest, FreeFallMatchesGravity) {
  const WorldConfig world;
  const VehicleParams vehicle;
  QuadrotorWorld w(world, vehicle);
  w.reset(InitialPose{{0, 0, 10.0}, 0.0});
  constexpr int kSteps = 1000;  // 1 s
  for (int i = 0; i < kSteps; ++i) w.step(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 1e-3);
  const double drop = 10.0 - w.body().p_W.z();
  EXPECT_NEAR(drop, 0.5 * world.gravity_mps2, 0.5 * world.gravity_mps2 * 2e-3);  // semi-implicit Euler bias ~0.1%
  EXPECT_NEAR(w.body().v_W.z(), -world.gravity_mps2, 1e-9);
  EXPECT_EQ(w.contact(), Contact::None);
}

TEST_F(PhysicsSimTest, FlyingIntoTheBoardIsACrash) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({1.6, 0, 0.8}, 200));
  fly(sim, Eigen::Vector3d(0.35, 0, 0), [](const VehicleState&) {});
  const EpisodeStatus st = sim.finish_status();
  EXPECT_EQ(st.outcome, EpisodeOutcome::Crashed);
  EXPECT_THAT(st.reason, HasSubstr("marker board"));
  EXPECT_TRUE(sim.state().terminal);
  EXPECT_TRUE(sim.state().crashed);
  EXPECT_LT(st.steps_completed, 200U);
  // Contact happens at the board face minus the vehicle's radius.
  EXPECT_NEAR(st.final_p_W.x(), world_.marker.center_W.x() - cfg_.vehicle.collision_radius_m, 0.02);
}

TEST_F(PhysicsSimTest, ABoardThatDoesNotCollideLetsTheVehicleFlyThroughIt) {
  cfg_.board_collides = false;
  PhysicsSim sim(world_, cfg_);
  sim.start(request({1.6, 0, 0.8}, 100));
  fly(sim, Eigen::Vector3d(0.35, 0, 0), [](const VehicleState&) {});
  const EpisodeStatus st = sim.finish_status();
  EXPECT_EQ(st.outcome, EpisodeOutcome::Completed) << st.reason;
  EXPECT_EQ(st.steps_completed, 100U);
  EXPECT_GT(st.final_p_W.x(), world_.marker.center_W.x() + 0.3);  // 4 s at up to 0.35 m/s from 1.6 m
}

TEST_F(PhysicsSimTest, MotorsOffWatchdogDropsTheVehicleOntoTheFloor) {
  cfg_.lockstep.motors_off_after_s = 0.1;
  PhysicsSim sim(world_, cfg_);
  sim.start(request({0, 0, 0.5}, 200));
  while (sim.running()) {
    sim.begin_step();
    sim.apply_watchdog(WatchdogCause::DeadlineMissed, 1.0);
  }
  EXPECT_EQ(sim.finish_status().outcome, EpisodeOutcome::Crashed);
  EXPECT_THAT(sim.finish_status().reason, HasSubstr("floor"));
  EXPECT_GT(sim.finish_status().missed_deadlines, 0U);
}

TEST_F(PhysicsSimTest, LeavingTheBoundsEndsTheEpisode) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({0, 2.3, 1.0}, 200));
  fly(sim, Eigen::Vector3d(0, 0.35, 0), [](const VehicleState&) {});
  EXPECT_EQ(sim.finish_status().outcome, EpisodeOutcome::OutOfBounds);
  EXPECT_TRUE(sim.state().out_of_bounds);
}

TEST_F(PhysicsSimTest, InvalidRequestsAreRefusedWithAReason) {
  PhysicsSim sim(world_, cfg_);
  EXPECT_FALSE(sim.check_request(request({0, 0, 1}, 10)));
  EXPECT_THAT(*sim.check_request(request({0, 0, 1}, 10, 0)), HasSubstr("episode_id"));
  EXPECT_THAT(*sim.check_request(request({0, 0, 1}, 0)), HasSubstr("num_steps"));
  EXPECT_THAT(*sim.check_request(request({0, 0, 1}, cfg_.max_steps + 1)), HasSubstr("max_steps"));
  EXPECT_THAT(*sim.check_request(request({std::nan(""), 0, 1}, 10)), HasSubstr("not finite"));
  EXPECT_THAT(*sim.check_request(request({9, 0, 1}, 10)), HasSubstr("outside"));
  EXPECT_THAT(*sim.check_request(request({0, 0, 0.005}, 10)), HasSubstr("floor"));
  EXPECT_THAT(*sim.check_request(request({2.2, 0.05, 0.8}, 10)), HasSubstr("board"));
}

TEST_F(PhysicsSimTest, CommandsAreClassifiedByEpisodeStepSourceAndRange) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({0, 0, 1}, 10, 5));
  sim.begin_step();
  sim.apply(command(sim, {0.1, 0, 0}));
  sim.begin_step();  // step 1
  std::string why;
  auto cmd = [&](std::uint32_t ep, std::uint32_t k, CommandSource s, Eigen::Vector3d v) {
    return sim.check(VelocityCommand{ep, k, s, v, 0.0}, &why);
  };
  EXPECT_EQ(cmd(5, 1, CommandSource::Expert, {0.1, 0, 0}), CommandVerdict::Accept);
  EXPECT_EQ(cmd(5, 0, CommandSource::Expert, {0.1, 0, 0}), CommandVerdict::Stale);
  EXPECT_EQ(cmd(4, 1, CommandSource::Expert, {0.1, 0, 0}), CommandVerdict::Stale);
  EXPECT_EQ(cmd(5, 2, CommandSource::Expert, {0.1, 0, 0}), CommandVerdict::Early);
  EXPECT_EQ(cmd(5, 1, CommandSource::Snn, {0.1, 0, 0}), CommandVerdict::OtherSource);
  EXPECT_EQ(cmd(5, 1, CommandSource::Expert, {std::numeric_limits<double>::infinity(), 0, 0}), CommandVerdict::Invalid);
  EXPECT_THAT(why, HasSubstr("non-finite"));
  EXPECT_EQ(cmd(5, 1, CommandSource::Expert, {0, 1.5, 0}), CommandVerdict::Invalid);
  EXPECT_THAT(why, HasSubstr("out of range"));
  EXPECT_EQ(sim.check(VelocityCommand{5, 0, CommandSource::Expert, Eigen::Vector3d::Zero(), 0.0}, nullptr, true), CommandVerdict::Accept)
      << "real-time mode accepts the newest command for any published step";
}

TEST_F(PhysicsSimTest, WatchdogStepsAreCountedAndFlaggedInTheNextState) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({0, 0, 1}, 10));
  sim.begin_step();
  sim.apply_watchdog(WatchdogCause::DeadlineMissed);
  const VehicleState& s1 = sim.begin_step();
  EXPECT_TRUE(s1.watchdog_active);
  EXPECT_EQ(s1.applied_source, CommandSource::None);
  EXPECT_EQ(s1.missed_deadlines, 1U);
  sim.note_rejected_command();
  sim.apply_watchdog(WatchdogCause::CommandRejected);
  const VehicleState& s2 = sim.begin_step();
  EXPECT_EQ(s2.missed_deadlines, 1U) << "a rejection is not a missed deadline";
  EXPECT_EQ(s2.rejected_commands, 1U);
  sim.apply(command(sim, {0.1, 0, 0}));
  const VehicleState& s3 = sim.begin_step();
  EXPECT_FALSE(s3.watchdog_active);
  EXPECT_EQ(s3.applied_source, CommandSource::Expert);
  EXPECT_EQ(s3.applied_v_W, Eigen::Vector3d(0.1, 0, 0));
}

TEST_F(PhysicsSimTest, SourceSelectionTakesEffectAtTheNextStepOrExactlyAtItsScheduledStep) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({0, 0, 1}, 20, 3));
  std::vector<CommandSource> active;
  while (sim.running()) {
    if (sim.step() == 4) sim.submit_source_select(SourceSelect{CommandSource::External, 0, SourceSelect::kNextStep, "t"});
    if (sim.step() == 5) sim.submit_source_select(SourceSelect{CommandSource::Snn, 3, 12, "t"});
    const VehicleState& s = sim.begin_step();
    active.push_back(s.active_source);
    sim.apply(command(sim, Eigen::Vector3d::Zero(), s.active_source));
  }
  ASSERT_EQ(active.size(), 20U);
  for (std::size_t k = 0; k < 20; ++k) {
    const CommandSource want = k < 4 ? CommandSource::Expert : k < 12 ? CommandSource::External : CommandSource::Snn;
    EXPECT_EQ(active[k], want) << "step " << k;
  }
  EXPECT_EQ(sim.late_selections(), 0U);
  // An episode that asks for SOURCE_NONE starts with the latched (last) selection.
  EpisodeRequest r = request({0, 0, 1}, 5, 4);
  r.source = CommandSource::None;
  sim.start(r);
  EXPECT_EQ(sim.begin_step().active_source, CommandSource::Snn);
}

TEST_F(PhysicsSimTest, ASelectionBetweenEpisodesLatchesButAnEpisodeNamingItsSourceGetsThatSource) {
  PhysicsSim sim(world_, cfg_);
  sim.submit_source_select(SourceSelect{CommandSource::Snn, 0, SourceSelect::kNextStep, "t"});
  sim.start(request({0, 0, 1}, 5, 1));  // source expert
  EXPECT_EQ(sim.begin_step().active_source, CommandSource::Expert);
  while (sim.running()) {
    sim.apply(command(sim, Eigen::Vector3d::Zero()));
    if (sim.running()) sim.begin_step();
  }
  EpisodeRequest keep = request({0, 0, 1}, 5, 2);
  keep.source = CommandSource::None;
  sim.start(keep);
  EXPECT_EQ(sim.begin_step().active_source, CommandSource::Snn) << "SOURCE_NONE keeps the latched selection";
}

TEST_F(PhysicsSimTest, AScheduledSelectionThatArrivesLateIsAppliedAndCounted) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({0, 0, 1}, 10));
  for (int k = 0; k < 6; ++k) {
    sim.begin_step();
    sim.apply(command(sim, Eigen::Vector3d::Zero()));
  }
  sim.submit_source_select(SourceSelect{CommandSource::External, 0, 2, "late"});
  EXPECT_EQ(sim.begin_step().active_source, CommandSource::External);
  EXPECT_EQ(sim.late_selections(), 1U);
}

TEST_F(PhysicsSimTest, EveryAppliedSelectionReportsTheEpisodeAndTheFirstStepItDrives) {
  PhysicsSim sim(world_, cfg_);
  sim.submit_source_select(SourceSelect{CommandSource::Snn, 0, SourceSelect::kNextStep, "idle"});
  ASSERT_EQ(sim.switches().size(), 1U);
  EXPECT_EQ(sim.switches()[0].episode_id, 0U) << "applied between episodes";
  EXPECT_EQ(sim.switches()[0].effective_step, SourceSwitch::kBetweenEpisodes);
  EXPECT_EQ(sim.switches()[0].previous_source, CommandSource::Expert);
  sim.clear_switches();

  sim.start(request({0, 0, 1}, 20, 7));  // names the expert
  std::vector<SourceSwitch> seen;
  while (sim.running()) {
    if (sim.step() == 4) sim.submit_source_select(SourceSelect{CommandSource::External, 0, SourceSelect::kNextStep, "a"});
    if (sim.step() == 5) sim.submit_source_select(SourceSelect{CommandSource::Snn, 7, 12, "b"});
    if (sim.step() == 14) sim.submit_source_select(SourceSelect{CommandSource::Snn, 0, SourceSelect::kNextStep, "c"});
    if (sim.step() == 16) sim.submit_source_select(SourceSelect{CommandSource::Expert, 0, 15, "d"});
    EXPECT_TRUE(sim.switches().empty()) << "nothing applies before begin_step";
    const VehicleState& s = sim.begin_step();
    for (const SourceSwitch& sw : sim.switches()) {
      EXPECT_EQ(sw.effective_step, static_cast<std::int64_t>(s.step)) << sw.requested_by;
      EXPECT_EQ(s.active_source, sw.source) << "State(effective_step) carries the new source";
      seen.push_back(sw);
    }
    sim.clear_switches();
    sim.apply(command(sim, Eigen::Vector3d::Zero(), s.active_source));
  }
  ASSERT_EQ(seen.size(), 4U);
  EXPECT_EQ(seen[0].requested_by, "a");
  EXPECT_EQ(seen[0].effective_step, 4);
  EXPECT_EQ(seen[0].previous_source, CommandSource::Expert);
  EXPECT_EQ(seen[0].requested_step, SourceSelect::kNextStep);
  EXPECT_EQ(seen[1].requested_by, "b");
  EXPECT_EQ(seen[1].effective_step, 12);
  EXPECT_EQ(seen[1].requested_step, 12);
  EXPECT_EQ(seen[1].previous_source, CommandSource::External);
  EXPECT_EQ(seen[1].episode_id, 7U);
  EXPECT_EQ(seen[2].requested_by, "c") << "a selection of the source already active is answered too";
  EXPECT_EQ(seen[2].previous_source, CommandSource::Snn);
  EXPECT_EQ(seen[2].source, CommandSource::Snn);
  EXPECT_EQ(seen[3].requested_by, "d");
  EXPECT_TRUE(seen[3].late) << "scheduled for step 15, applied at 16";
  EXPECT_EQ(seen[3].effective_step, 16);
  EXPECT_FALSE(seen[0].late || seen[1].late || seen[2].late);
}

// Flies a fixed command pattern and returns every published state's raw bytes of interest.
std::vector<double> trajectory(PhysicsSim& sim, const EpisodeRequest& r) {
  std::vector<double> out;
  sim.start(r);
  while (sim.running()) {
    const VehicleState& s = sim.begin_step();
    for (double v : {s.body.p_W.x(), s.body.p_W.y(), s.body.p_W.z(), s.body.v_W.x(), s.body.q_WB.w(), s.body.omega_B.y()}) {
      out.push_back(v);
    }
    const double t = s.sim_time_s;
    sim.apply(VelocityCommand{r.episode_id, s.step, CommandSource::Expert,
                              {0.3 * std::sin(t), 0.2 * std::cos(2 * t), 0.1 * std::sin(3 * t)}, 0.0});
  }
  return out;
}

TEST_F(PhysicsSimTest, EpisodesAreBitIdenticalWhateverRanBefore) {
  const EpisodeRequest r = request({-1.5, 0.4, 0.85}, 120, 9);
  PhysicsSim fresh(world_, cfg_);
  const auto a = trajectory(fresh, r);
  PhysicsSim used(world_, cfg_);
  trajectory(used, request({0.5, -0.5, 0.9}, 80, 8));  // a different episode first
  const auto b = trajectory(used, r);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

TEST_F(PhysicsSimTest, CompletedEpisodeReportsItsEnd) {
  PhysicsSim sim(world_, cfg_);
  sim.start(request({0, 0, 1}, 7, 2));
  int published = 0;
  fly(sim, Eigen::Vector3d::Zero(), [&](const VehicleState& s) {
    EXPECT_FALSE(s.terminal);
    EXPECT_EQ(s.step, static_cast<std::uint32_t>(published));
    ++published;
  });
  EXPECT_EQ(published, 7);
  const EpisodeStatus st = sim.finish_status();
  EXPECT_EQ(st.event, EpisodeEvent::Finished);
  EXPECT_EQ(st.outcome, EpisodeOutcome::Completed);
  EXPECT_EQ(st.steps_completed, 7U);
  EXPECT_TRUE(sim.state().terminal);
  EXPECT_EQ(sim.state().step, 7U);
  EXPECT_DOUBLE_EQ(st.sim_time_s, 7 * 0.04);
}

TEST(WatchdogStageTest, FollowsTheFirmwareTimeouts) {
  EXPECT_EQ(watchdog_stage(0.1, 0.5, 2.0), WatchdogStage::Normal);
  EXPECT_EQ(watchdog_stage(0.5, 0.5, 2.0), WatchdogStage::LevelHold);
  EXPECT_EQ(watchdog_stage(1.99, 0.5, 2.0), WatchdogStage::LevelHold);
  EXPECT_EQ(watchdog_stage(2.0, 0.5, 2.0), WatchdogStage::MotorsOff);
  EXPECT_EQ(watchdog_stage(99.0, 0.5, 0.0), WatchdogStage::LevelHold) << "0 disables the motor cut";
}

}  // namespace
}  // namespace spikeservo::physics
