#include "spikeservo/physics/onboard_controller.hpp"

#include <gtest/gtest.h>

#include <numbers>

namespace spikeservo::physics {
namespace {

BodyState level_at_rest(double yaw_rad = 0.0) {
  BodyState s;
  s.p_W = {0, 0, 1};
  s.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  return s;
}

class OnboardControllerTest : public ::testing::Test {
 protected:
  ControllerParams params_;
  OnboardController ctrl_{params_, 1000.0};
};

TEST(EulerTest, ExtractsFluRollPitchYaw) {
  using Eigen::AngleAxisd;
  using Eigen::Vector3d;
  const Eigen::Quaterniond q(AngleAxisd(0.3, Vector3d::UnitZ()) * AngleAxisd(0.2, Vector3d::UnitY()) *
                             AngleAxisd(-0.1, Vector3d::UnitX()));
  const Vector3d rpy = euler_rpy(q);
  EXPECT_NEAR(rpy.x(), -0.1, 1e-12);
  EXPECT_NEAR(rpy.y(), 0.2, 1e-12);
  EXPECT_NEAR(rpy.z(), 0.3, 1e-12);
  // Positive pitch about +y tilts the nose (body +x) downward.
  const Vector3d nose = Eigen::Quaterniond(AngleAxisd(0.2, Vector3d::UnitY())) * Vector3d::UnitX();
  EXPECT_LT(nose.z(), 0.0);
}

TEST_F(OnboardControllerTest, ZeroSetpointAtRestKeepsLevelWithEqualMotorsAtThrustBase) {
  ctrl_.reset(0.0);
  const auto& m = ctrl_.update(0, VelocitySetpoint{}, level_at_rest());
  EXPECT_EQ(ctrl_.roll_setpoint_deg(), 0.0);
  EXPECT_EQ(ctrl_.pitch_setpoint_deg(), 0.0);
  EXPECT_EQ(ctrl_.thrust_pwm(), params_.thrust_base_pwm);
  for (double v : m) EXPECT_EQ(v, params_.thrust_base_pwm);
}

TEST_F(OnboardControllerTest, ForwardVelocityDemandPitchesNoseDownWithinTheTiltLimit) {
  ctrl_.reset(0.0);
  ctrl_.update(0, VelocitySetpoint{{0.1, 0, 0}, 0, false}, level_at_rest());
  EXPECT_GT(ctrl_.pitch_setpoint_deg(), 0.0);
  EXPECT_NEAR(ctrl_.pitch_setpoint_deg(), 25.0 * 0.1 + 1.0 * 0.1 * 0.01, 1e-12);
  ctrl_.reset(0.0);
  ctrl_.update(0, VelocitySetpoint{{5.0, 0, 0}, 0, false}, level_at_rest());
  EXPECT_EQ(ctrl_.pitch_setpoint_deg(), params_.max_tilt_deg);
}

TEST_F(OnboardControllerTest, LeftwardDemandRollsRightSideUpAndClimbAddsThrust) {
  ctrl_.reset(0.0);
  ctrl_.update(0, VelocitySetpoint{{0, 0.2, 0.1}, 0, false}, level_at_rest());
  EXPECT_LT(ctrl_.roll_setpoint_deg(), 0.0);
  EXPECT_GT(ctrl_.thrust_pwm(), params_.thrust_base_pwm);
  ctrl_.reset(0.0);
  ctrl_.update(0, VelocitySetpoint{{0, 0, -5.0}, 0, false}, level_at_rest());
  EXPECT_EQ(ctrl_.thrust_pwm(), params_.thrust_min_pwm);
}

TEST_F(OnboardControllerTest, VelocityIsControlledInTheYawAlignedFrame) {
  // Facing +y_W, a +x_W demand is to the vehicle's right (-y_B): roll left side up (roll > 0).
  ctrl_.reset(std::numbers::pi / 2);
  ctrl_.update(0, VelocitySetpoint{{0.2, 0, 0}, 0, false}, level_at_rest(std::numbers::pi / 2));
  EXPECT_GT(ctrl_.roll_setpoint_deg(), 0.0);
  EXPECT_NEAR(ctrl_.pitch_setpoint_deg(), 0.0, 1e-9);
}

TEST_F(OnboardControllerTest, LoopsRunOnlyAtTheirOwnRates) {
  ctrl_.reset(0.0);
  ctrl_.update(0, VelocitySetpoint{}, level_at_rest());
  // Ticks 1..9 are not velocity ticks: a new demand is not seen until tick 10.
  for (std::uint64_t t = 1; t < 10; ++t) {
    ctrl_.update(t, VelocitySetpoint{{0.3, 0, 0}, 0, false}, level_at_rest());
    EXPECT_EQ(ctrl_.pitch_setpoint_deg(), 0.0) << "tick " << t;
  }
  ctrl_.update(10, VelocitySetpoint{{0.3, 0, 0}, 0, false}, level_at_rest());
  EXPECT_GT(ctrl_.pitch_setpoint_deg(), 0.0);
  // Motors change only on attitude ticks (every 2nd).
  BodyState tilted = level_at_rest();
  tilted.omega_B = {0.5, 0, 0};
  const auto before = ctrl_.motor_pwm();
  ctrl_.update(11, VelocitySetpoint{{0.3, 0, 0}, 0, false}, tilted);
  EXPECT_EQ(ctrl_.motor_pwm(), before);
  ctrl_.update(12, VelocitySetpoint{{0.3, 0, 0}, 0, false}, tilted);
  EXPECT_NE(ctrl_.motor_pwm(), before);
}

TEST_F(OnboardControllerTest, RollRateDisturbanceIsOpposed) {
  ctrl_.reset(0.0);
  BodyState s = level_at_rest();
  s.omega_B = {1.0, 0, 0};  // rolling left side up
  const auto& m = ctrl_.update(0, VelocitySetpoint{}, s);
  EXPECT_LT(m[2] + m[3], m[0] + m[1]) << "left motors must drop to stop the roll";
}

TEST_F(OnboardControllerTest, MotorsOffStopsEverything) {
  ctrl_.reset(0.0);
  ctrl_.update(0, VelocitySetpoint{{0.3, 0, 0}, 0, false}, level_at_rest());
  const auto& m = ctrl_.update(2, VelocitySetpoint{{0.3, 0, 0}, 0, true}, level_at_rest());
  for (double v : m) EXPECT_EQ(v, 0.0);
}

}  // namespace
}  // namespace spikeservo::physics
