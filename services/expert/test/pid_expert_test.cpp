#include "spikeservo/expert/pid_expert.hpp"

#include <gtest/gtest.h>

namespace spikeservo::expert {
namespace {

VehicleState at(Eigen::Vector3d p, Eigen::Vector3d v, std::uint32_t step, std::uint32_t episode = 1) {
  VehicleState s;
  s.episode_id = episode;
  s.step = step;
  s.sim_time_s = 0.04 * step;
  s.body.p_W = p;
  s.body.v_W = v;
  return s;
}

class PidExpertTest : public ::testing::Test {
 protected:
  ExpertConfig cfg_;
  const Eigen::Vector3d target_{2.0, 0.0, 0.8};
};

TEST_F(PidExpertTest, AtTheTargetAndAtRestItCommandsNothing) {
  PidExpert e(cfg_, target_);
  const auto c = e.command(at(target_, Eigen::Vector3d::Zero(), 0));
  EXPECT_EQ(c.v_W, Eigen::Vector3d::Zero());
  EXPECT_EQ(c.yaw_rate_radps, 0.0);
  EXPECT_EQ(c.source, CommandSource::Expert);
}

TEST_F(PidExpertTest, PointsTowardTheTargetAndClipsPerAxis) {
  PidExpert e(cfg_, target_);
  const auto c = e.command(at({0.0, 1.0, 0.9}, Eigen::Vector3d::Zero(), 0, 4));
  EXPECT_DOUBLE_EQ(c.v_W.x(), 0.35);   // 2 m ahead: saturated
  EXPECT_DOUBLE_EQ(c.v_W.y(), -0.35);  // 1 m to the left of the target: go right
  EXPECT_NEAR(c.v_W.z(), -cfg_.kp.z() * 0.1, 1e-12);
  EXPECT_EQ(c.episode_id, 4U);
  const auto near = e.command(at({1.9, 0.0, 0.8}, Eigen::Vector3d::Zero(), 1, 4));
  EXPECT_NEAR(near.v_W.x(), cfg_.kp.x() * 0.1 + cfg_.ki.x() * 0.1 * 0.04, 1e-12);
}

TEST_F(PidExpertTest, VelocityFeedbackDampsTheApproach) {
  PidExpert e(cfg_, target_);
  const auto still = e.command(at({1.8, 0, 0.8}, Eigen::Vector3d::Zero(), 0));
  PidExpert f(cfg_, target_);
  const auto moving = f.command(at({1.8, 0, 0.8}, {0.3, 0, 0}, 0));
  EXPECT_LT(moving.v_W.x(), still.v_W.x());
}

TEST_F(PidExpertTest, IntegratorUsesSimulatedTimeAndResetsWithTheEpisode) {
  PidExpert e(cfg_, target_);
  const Eigen::Vector3d p{1.9, 0.0, 0.8};
  e.command(at(p, Eigen::Vector3d::Zero(), 0));
  EXPECT_EQ(e.integral().x(), 0.0) << "no time has passed at step 0";
  e.command(at(p, Eigen::Vector3d::Zero(), 1));
  EXPECT_NEAR(e.integral().x(), 0.1 * 0.04, 1e-12);
  e.command(at(p, Eigen::Vector3d::Zero(), 3));  // two periods later
  EXPECT_NEAR(e.integral().x(), 0.1 * 0.04 + 0.1 * 0.08, 1e-12);
  e.command(at(p, Eigen::Vector3d::Zero(), 5, 2));  // a new episode id
  EXPECT_EQ(e.integral().x(), 0.0);
}

TEST_F(PidExpertTest, SaturationDoesNotWindTheIntegratorUp) {
  PidExpert e(cfg_, target_);
  for (std::uint32_t k = 0; k < 500; ++k) e.command(at({-2.0, 0.0, 0.8}, Eigen::Vector3d::Zero(), k));
  EXPECT_EQ(e.integral().x(), 0.0);
  // Unsaturated, it integrates up to its limit and no further.
  for (std::uint32_t k = 500; k < 3000; ++k) e.command(at({1.9, 0.0, 0.8}, {0.08, 0, 0}, k));
  EXPECT_DOUBLE_EQ(e.integral().x(), cfg_.integral_limit_ms.x());
}

TEST(ExpertConfigTest, ShippedConfigLoadsAndNegativeGainsAreRejected) {
  EXPECT_NO_THROW(config::from_yaml<ExpertConfig>(YAML::Load("kp: [1, 1, 1]"), "expert.yaml"));
  EXPECT_THROW(config::from_yaml<ExpertConfig>(YAML::Load("kd: [1, -1, 1]"), "expert.yaml"), config::ConfigError);
  EXPECT_THROW(config::from_yaml<ExpertConfig>(YAML::Load("v_max_mps: [0.35, 0, 0.25]"), "expert.yaml"),
               config::ConfigError);
}

}  // namespace
}  // namespace spikeservo::expert
