#include "spikeservo/msgs/adapters.hpp"

#include <gtest/gtest.h>

namespace spikeservo::msgs {
namespace {

namespace wire = spikeservo::msg;

TEST(AdaptersTest, VehicleStateRoundTripsEveryFieldBitForBit) {
  VehicleState s;
  s.episode_id = 7;
  s.step = 123;
  s.episode = {0xFEDCBA9876543210ULL, 600, 41};
  s.sim_time_s = 4.92;
  s.body.p_W = {0.1 / 3.0, -1.0 / 7.0, 0.8};
  s.body.v_W = {1e-17, -0.3, 0.25};
  s.body.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  s.body.omega_B = {0.5, -0.25, 1e-9};
  s.active_source = CommandSource::Snn;
  s.applied_source = CommandSource::Expert;
  s.applied_v_W = {0.35, -0.35, 0.25};
  s.applied_yaw_rate_radps = 0.01;
  s.motor_pwm = {1, 2, 3, 65535};
  s.rotor_speed_radps = {1900.5, 1901.25, 1902, 3052};
  s.crashed = true;
  s.terminal = true;
  s.watchdog_active = true;
  s.missed_deadlines = 3;
  s.rejected_commands = 2;
  const auto back = from_msg(to_msg(s));
  ASSERT_TRUE(back);
  EXPECT_EQ(back->episode_id, 7U);
  EXPECT_EQ(back->step, 123U);
  EXPECT_EQ(back->episode.seed, s.episode.seed);
  EXPECT_EQ(back->episode.num_steps, 600U);
  EXPECT_EQ(back->episode.snn_weights_version, 41U);
  EXPECT_EQ(back->sim_time_s, 4.92);
  EXPECT_EQ(back->body.p_W, s.body.p_W);
  EXPECT_EQ(back->body.v_W, s.body.v_W);
  EXPECT_EQ(back->body.q_WB.coeffs(), s.body.q_WB.coeffs());
  EXPECT_EQ(back->body.omega_B, s.body.omega_B);
  EXPECT_EQ(back->active_source, CommandSource::Snn);
  EXPECT_EQ(back->applied_source, CommandSource::Expert);
  EXPECT_EQ(back->applied_v_W, s.applied_v_W);
  EXPECT_EQ(back->applied_yaw_rate_radps, 0.01);
  EXPECT_EQ(back->motor_pwm, s.motor_pwm);
  EXPECT_EQ(back->rotor_speed_radps, s.rotor_speed_radps);
  EXPECT_TRUE(back->terminal);
  EXPECT_TRUE(back->crashed);
  EXPECT_FALSE(back->out_of_bounds);
  EXPECT_TRUE(back->watchdog_active);
  EXPECT_EQ(back->missed_deadlines, 3U);
  EXPECT_EQ(back->rejected_commands, 2U);
  s.crashed = false;
  s.out_of_bounds = true;
  const auto flags = from_msg(to_msg(s));
  ASSERT_TRUE(flags);
  EXPECT_FALSE(flags->crashed);
  EXPECT_TRUE(flags->out_of_bounds);
}

TEST(AdaptersTest, CommandRoundTripsAndUnknownSourceIsRejected) {
  VelocityCommand c{3, 9, CommandSource::External, {0.1, 0.2, -0.3}, 0.0};
  wire::Command m = to_msg(c);
  EXPECT_EQ(m.source(), wire::Command_Constants::SOURCE_EXTERNAL);
  const auto back = from_msg(m);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->v_W, c.v_W);
  EXPECT_EQ(back->step, 9U);
  m.source(42);
  EXPECT_FALSE(from_msg(m));
}

TEST(AdaptersTest, EpisodeRequestAndStatusRoundTrip) {
  EpisodeRequest r{11, 0xFFFFFFFFFFFFFFFFULL, {{-1.5, 0.5, 0.8}, 0.1}, 3, CommandSource::Snn,
                   {CommandSource::Expert, CommandSource::Snn, CommandSource::External}, 17};
  const auto r2 = from_msg(to_msg(r));
  ASSERT_TRUE(r2);
  EXPECT_EQ(r2->episode_id, 11U);
  EXPECT_EQ(r2->seed, r.seed);
  EXPECT_EQ(r2->pose.p_W, r.pose.p_W);
  EXPECT_EQ(r2->pose.yaw_rad, 0.1);
  EXPECT_EQ(r2->num_steps, 3U);
  EXPECT_EQ(r2->source, CommandSource::Snn);
  EXPECT_EQ(r2->source_schedule, r.source_schedule);
  EXPECT_EQ(r2->snn_weights_version, 17U);
  auto bad_schedule = to_msg(r);
  bad_schedule.source_schedule()[1] = 9;
  EXPECT_FALSE(from_msg(bad_schedule)) << "an unknown source anywhere in the schedule rejects the request";

  EpisodeStatus s;
  s.episode_id = 11;
  s.event = EpisodeEvent::Finished;
  s.outcome = EpisodeOutcome::Crashed;
  s.reason = std::string(400, 'x');  // longer than the bounded IDL string
  s.final_p_W = {2.1, 0, 0.8};
  const auto m = to_msg(s);
  EXPECT_EQ(m.reason().size(), 255U);
  const auto s2 = from_msg(m);
  ASSERT_TRUE(s2);
  EXPECT_EQ(s2->outcome, EpisodeOutcome::Crashed);
  EXPECT_EQ(s2->event, EpisodeEvent::Finished);
  EXPECT_EQ(s2->final_p_W, s.final_p_W);
  wire::EpisodeStatus bad = m;
  bad.outcome(99);
  EXPECT_FALSE(from_msg(bad));
}

TEST(AdaptersTest, SourceSelectRejectsNoneAndInvalidSteps) {
  SourceSelect s{CommandSource::External, 4, 50, "test"};
  auto m = to_msg(s);
  const auto back = from_msg(m);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->effective_step, 50);
  EXPECT_EQ(back->episode_id, 4U);
  m.effective_step(-2);
  EXPECT_FALSE(from_msg(m));
  m.effective_step(-1);
  m.source(wire::Command_Constants::SOURCE_NONE);
  EXPECT_FALSE(from_msg(m));
}

TEST(AdaptersTest, SourceSwitchRoundTripsEveryFieldAndRejectsUnknownValues) {
  const SourceSwitch s{CommandSource::Snn, CommandSource::External, 17, 151, 150, true, "viewer:pid 9 #3"};
  auto m = to_msg(s);
  const auto back = from_msg(m);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->source, s.source);
  EXPECT_EQ(back->previous_source, s.previous_source);
  EXPECT_EQ(back->episode_id, s.episode_id);
  EXPECT_EQ(back->effective_step, s.effective_step);
  EXPECT_EQ(back->requested_step, s.requested_step);
  EXPECT_EQ(back->late, s.late);
  EXPECT_EQ(back->requested_by, s.requested_by);
  m.source(99);
  EXPECT_FALSE(from_msg(m));
  m = to_msg(s);
  m.effective_step(-2);
  EXPECT_FALSE(from_msg(m));
  m = to_msg(s);
  m.requested_step(-2);
  EXPECT_FALSE(from_msg(m));
}

TEST(AdaptersTest, FeaturesAndTelemetryRoundTrip) {
  FeatureVector f;
  f.episode_id = 4;
  f.step = 5;
  f.episode = {99, 250, 3};
  f.o = {1.0F, -0.5F, 0.25F, 0.1F, -1.0F, 1.0F};
  f.visible = true;
  f.valid = false;
  f.frames_since_seen = 12;
  f.corners_px = {1, 2, 3, 4, 5, 6, 7, 8};
  f.compute_time_s = 6.5e-4;
  const FeatureVector f2 = from_msg(to_msg(f));
  EXPECT_EQ(f2.episode_id, 4U);
  EXPECT_EQ(f2.step, 5U);
  EXPECT_EQ(f2.episode.seed, 99U);
  EXPECT_EQ(f2.episode.num_steps, 250U);
  EXPECT_EQ(f2.episode.snn_weights_version, 3U);
  EXPECT_EQ(f2.o, f.o);
  EXPECT_FALSE(f2.valid);
  EXPECT_TRUE(f2.visible);
  EXPECT_EQ(f2.frames_since_seen, 12U);
  EXPECT_EQ(f2.corners_px, f.corners_px);
  EXPECT_EQ(f2.compute_time_s, 6.5e-4);

  SnnTelemetrySample t{1, 2, 0.12F, 123, 4, {0.1F, 0.2F, 0.3F}, 1e-5};
  const SnnTelemetrySample t2 = from_msg(to_msg(t));
  EXPECT_EQ(t2.mean_rate, t.mean_rate);
  EXPECT_EQ(t2.v_cmd, t.v_cmd);
  EXPECT_EQ(t2.spike_count, 123U);
}

TEST(MsgAdapters, SnnWeightsRoundTripKeepsTheBlobAndCutsAnOverlongNote) {
  SnnWeightsUpdate w;
  w.version = 7;
  w.crc32 = 0xDEADBEEF;
  w.episodes_trained = 300;
  w.note = std::string(400, 'n');
  w.blob = {1, 2, 3, 250};
  const SnnWeightsUpdate w2 = from_msg(to_msg(w));
  EXPECT_EQ(w2.version, 7U);
  EXPECT_EQ(w2.format, SnnWeightsUpdate::kFormatSafetensors);
  EXPECT_EQ(w2.crc32, 0xDEADBEEFU);
  EXPECT_EQ(w2.episodes_trained, 300U);
  EXPECT_EQ(w2.blob, w.blob);
  EXPECT_EQ(w2.note.size(), 255U);
}

}  // namespace
}  // namespace spikeservo::msgs
