#include "spikeservo/camera/episode_seeds.hpp"

#include <gtest/gtest.h>

namespace spikeservo::camera {
namespace {

TEST(EpisodeSeeds, FindsAnnouncedSeedsAndKeepsABoundedNumber) {
  EpisodeSeeds s;
  EXPECT_FALSE(s.find(7));
  s.started(7, 42);
  EXPECT_EQ(s.find(7), 42U);
  s.started(7, 43);  // the same id requested again
  EXPECT_EQ(s.find(7), 43U);
  for (std::uint32_t id = 100; id < 1000; ++id) s.started(id, id);
  EXPECT_EQ(s.size(), EpisodeSeeds::kKept);
  EXPECT_EQ(s.find(999), 999U);
}

// States of episodes physics never started cost one wait, not one wait each.
TEST(EpisodeSeeds, AfterATimedOutWaitItIsNotWorthWaitingUntilTheNextStarted) {
  EpisodeSeeds s;
  EXPECT_TRUE(s.worth_waiting());
  s.missed();
  EXPECT_FALSE(s.worth_waiting());
  s.missed();
  EXPECT_FALSE(s.worth_waiting());
  s.started(5, 1);
  EXPECT_TRUE(s.worth_waiting());
}

}  // namespace
}  // namespace spikeservo::camera
