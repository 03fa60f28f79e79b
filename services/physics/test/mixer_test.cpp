#include "spikeservo/physics/mixer.hpp"

#include <gtest/gtest.h>

namespace spikeservo::physics {
namespace {

TEST(MixerTest, CollectiveOnlyDrivesAllMotorsEqually) {
  const auto m = mix_quad_x({30000, 0, 0, 0});
  for (double v : m) EXPECT_EQ(v, 30000);
}

TEST(MixerTest, RollPitchYawMapToTheRightMotorPairs) {
  const auto roll = mix_quad_x({30000, 1000, 0, 0});
  EXPECT_EQ(roll[2], 30500);  // back-left
  EXPECT_EQ(roll[3], 30500);  // front-left
  EXPECT_EQ(roll[0], 29500);
  EXPECT_EQ(roll[1], 29500);
  const auto pitch = mix_quad_x({30000, 0, 1000, 0});  // nose down: back motors up
  EXPECT_EQ(pitch[1], 30500);
  EXPECT_EQ(pitch[2], 30500);
  EXPECT_EQ(pitch[0], 29500);
  const auto yaw = mix_quad_x({30000, 0, 0, 1000});  // counter-clockwise: clockwise rotors M2, M4 up
  EXPECT_EQ(yaw[1], 31000);
  EXPECT_EQ(yaw[3], 31000);
  EXPECT_EQ(yaw[0], 29000);
  EXPECT_EQ(yaw[2], 29000);
}

TEST(MixerTest, SaturationLowersAllMotorsAndKeepsTheDifferences) {
  const auto m = mix_quad_x({65000, 4000, 0, 0});
  EXPECT_EQ(m[3], kPwmMax);
  EXPECT_EQ(m[3] - m[0], 4000);
  const auto low = mix_quad_x({1000, 8000, 0, 0});
  EXPECT_EQ(low[0], 0.0);  // never negative
}

}  // namespace
}  // namespace spikeservo::physics
