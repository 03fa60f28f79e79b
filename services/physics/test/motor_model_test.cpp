#include "spikeservo/physics/motor_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace spikeservo::physics {
namespace {

TEST(MotorModelTest, PwmMapHasADeadBandAndSaturates) {
  const MotorParams m;
  EXPECT_EQ(pwm_to_speed_radps(m, 0.0), 0.0);
  EXPECT_EQ(pwm_to_speed_radps(m, 999.0), 0.0);
  EXPECT_NEAR(pwm_to_speed_radps(m, 30000.0), 0.04076521 * 30000 + 380.8359, 1e-9);
  EXPECT_EQ(pwm_to_speed_radps(m, 65535.0), m.max_speed_radps);
  EXPECT_NEAR(pwm_to_speed_radps(m, speed_to_pwm(m, 2000.0)), 2000.0, 1e-9);
}

TEST(MotorModelTest, HoverNeedsAboutThePwmTheFirmwareExpects) {
  // The firmware's thrust base (36000) assumes a hover near there; the rotor map must agree so
  // the firmware gains carry over (see docs/physics.md).
  const VehicleParams p;
  const double omega = std::sqrt(p.mass_kg * 9.81 / 4.0 / p.motor.thrust_coefficient_N_per_radps2);
  const double pwm = speed_to_pwm(p.motor, omega);
  EXPECT_GT(pwm, 36000.0);
  EXPECT_LT(pwm, 39000.0);
}

TEST(MotorModelTest, SpeedFollowsAFirstOrderLagWithSeparateUpAndDownConstants) {
  const VehicleParams p;
  MotorModel m(p);
  m.reset(0.0);
  const double target = pwm_to_speed_radps(p.motor, 40000.0);
  const Quad up{40000, 40000, 40000, 40000};
  const int n = static_cast<int>(std::lround(p.motor.time_constant_up_s / 1e-4));
  for (int i = 0; i < n; ++i) m.step(up, 1e-4);
  EXPECT_NEAR(m.speeds_radps()[0] / target, 1.0 - std::exp(-1.0), 1e-6);

  for (int i = 0; i < 2000; ++i) m.step(up, 1e-4);
  const double start = m.speeds_radps()[0];
  const int n_down = static_cast<int>(std::lround(p.motor.time_constant_down_s / 1e-4));
  for (int i = 0; i < n_down; ++i) m.step(Quad{}, 1e-4);
  EXPECT_NEAR(m.speeds_radps()[0] / start, std::exp(-1.0), 1e-3);
}

class WrenchTest : public ::testing::Test {
 protected:
  // Wrench with rotor speeds set by first stepping to steady state on `pwm`.
  Wrench at(const Quad& pwm, const Eigen::Vector3d& v_B = Eigen::Vector3d::Zero()) {
    MotorModel m(p_);
    for (int i = 0; i < 5000; ++i) m.step(pwm, 1e-3);
    return m.wrench(v_B);
  }
  VehicleParams p_;
};

TEST_F(WrenchTest, EqualRotorsGivePureThrustAlongBodyZ) {
  const Wrench w = at({38000, 38000, 38000, 38000});
  EXPECT_GT(w.force_B.z(), 0.0);
  EXPECT_NEAR(w.force_B.x(), 0.0, 1e-15);
  EXPECT_NEAR(w.torque_B.norm(), 0.0, 1e-15);
}

TEST_F(WrenchTest, LeftRotorsRollPositiveBackRotorsPitchPositiveClockwiseRotorsYawPositive) {
  const double lo = 37000, hi = 39000;
  const Wrench roll = at({lo, lo, hi, hi});  // M3, M4 on the left
  EXPECT_GT(roll.torque_B.x(), 0.0);
  EXPECT_NEAR(roll.torque_B.y(), 0.0, 1e-12);
  const Wrench pitch = at({lo, hi, hi, lo});  // M2, M3 at the back: nose goes down
  EXPECT_GT(pitch.torque_B.y(), 0.0);
  EXPECT_NEAR(pitch.torque_B.x(), 0.0, 1e-12);
  const Wrench yaw = at({lo, hi, lo, hi});  // M2, M4 spin clockwise: reaction is +z
  EXPECT_GT(yaw.torque_B.z(), 0.0);
  EXPECT_NEAR(yaw.torque_B.x(), 0.0, 1e-12);
  EXPECT_NEAR(yaw.torque_B.y(), 0.0, 1e-12);
}

TEST_F(WrenchTest, DragOpposesBodyVelocityAndScalesWithRotorSpeed) {
  const Eigen::Vector3d v(0.5, -0.2, 0.1);
  const Wrench slow = at({30000, 30000, 30000, 30000}, v);
  const Wrench still = at({30000, 30000, 30000, 30000});
  const Eigen::Vector3d drag = slow.force_B - still.force_B;
  EXPECT_LT(drag.x(), 0.0);
  EXPECT_GT(drag.y(), 0.0);
  EXPECT_LT(drag.z(), 0.0);
  const Wrench fast = at({45000, 45000, 45000, 45000}, v);
  const Wrench fast_still = at({45000, 45000, 45000, 45000});
  EXPECT_GT((fast.force_B - fast_still.force_B).norm(), drag.norm());
}

}  // namespace
}  // namespace spikeservo::physics
