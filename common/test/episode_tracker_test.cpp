#include "spikeservo/common/episode_ids.hpp"
#include "spikeservo/common/episode_tracker.hpp"

#include <gtest/gtest.h>

#include <set>

namespace spikeservo {
namespace {

TEST(EpisodeTracker, TheFirstSampleAnotherIdAndStepZeroAgainBeginAnEpisode) {
  EpisodeTracker t;
  EXPECT_FALSE(t.current());
  EXPECT_TRUE(t.begins(5, 3)) << "the first sample, even mid-episode (a late joiner)";
  EXPECT_FALSE(t.begins(5, 4));
  EXPECT_FALSE(t.begins(5, 4)) << "a duplicate is not a boundary";
  EXPECT_FALSE(t.begins(5, 2)) << "out of order, same episode";
  EXPECT_TRUE(t.begins(6, 7)) << "another id, at any step";
  EXPECT_EQ(t.current(), 6U);
  EXPECT_FALSE(t.begins(6, 8));
  EXPECT_TRUE(t.begins(6, 0)) << "the same request flown again";
  EXPECT_TRUE(t.begins(6, 0)) << "step 0 always starts over: a repeated State(0) gives the same episode";
  EXPECT_FALSE(t.begins(6, 1));
  t.reset();
  EXPECT_TRUE(t.begins(6, 2));
}

TEST(EpisodeIds, IdsAreConsecutiveFromAProcessBaseThatLeavesRoomBelowTheWrap) {
  for (int i = 0; i < 100; ++i) {
    const std::uint32_t b = episode_id_base();
    EXPECT_GE(b, 1U);
    EXPECT_LE(b, 0x40000000U);
  }
  EpisodeIds ids(41);
  EXPECT_EQ(ids.next(), 41U);
  EXPECT_EQ(ids.next(), 42U);
  std::set<std::uint32_t> bases;
  for (int i = 0; i < 20; ++i) bases.insert(episode_id_base());
  EXPECT_GT(bases.size(), 1U) << "the clock makes bases differ between calls (and processes)";
}

}  // namespace
}  // namespace spikeservo
