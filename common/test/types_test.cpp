#include "spikeservo/common/types.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace spikeservo {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

TEST(Observation, TheCameraRangeIsInsideAndAnythingElseIsOut) {
  EXPECT_TRUE(observation_in_range({1.0F, -1.0F, 1.0F, 0.0F, 0.5F, -0.5F}));
  EXPECT_TRUE(observation_in_range(kObservationLo));
  EXPECT_TRUE(observation_in_range(kObservationHi));
  EXPECT_FALSE(observation_in_range({-0.01F, 0, 0, 0, 0, 0})) << "q below 0";
  EXPECT_FALSE(observation_in_range({0, 0, 0, -0.5F, 0, 0})) << "s below 0";
  EXPECT_FALSE(observation_in_range({0, 1.5F, 0, 0, 0, 0}));
  EXPECT_FALSE(observation_in_range({0, 0, 0, 0, 0, std::numeric_limits<float>::max()}));
  EXPECT_FALSE(observation_in_range({0, 0, kNan, 0, 0, 0}));
  EXPECT_FALSE(observation_in_range({0, 0, 0, 0, -kInf, 0}));
}

TEST(Observation, ClampingZeroesNonFiniteComponentsAndClampsTheRestLikeTheCamera) {
  std::array<float, 6> o{kNan, 7.0F, -kInf, 0.25F, -3.0F, 1e30F};
  EXPECT_TRUE(clamp_observation(o));
  EXPECT_EQ(o, (std::array<float, 6>{0.0F, 1.0F, 0.0F, 0.25F, -1.0F, 1.0F}));
  EXPECT_TRUE(observation_in_range(o));
  EXPECT_FALSE(clamp_observation(o)) << "an observation in range is left as it is";
  std::array<float, 6> fine{1.0F, -0.3F, 0.2F, 0.1F, 0.0F, -0.0F};
  const auto before = fine;
  EXPECT_FALSE(clamp_observation(fine));
  EXPECT_EQ(fine, before);
}

}  // namespace
}  // namespace spikeservo
