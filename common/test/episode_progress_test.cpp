#include "spikeservo/common/episode_progress.hpp"

#include <gtest/gtest.h>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using Clock = EpisodeProgress::Clock;

const EpisodeProgress::Limits kLimits{20s, 40s, 2s};

EpisodeStatus status(std::uint32_t id, EpisodeEvent e) {
  EpisodeStatus s;
  s.episode_id = id;
  s.event = e;
  s.outcome = e == EpisodeEvent::Finished ? EpisodeOutcome::Completed : EpisodeOutcome::None;
  return s;
}

TEST(EpisodeProgress, StartedThenFinishedThenEverySampleEndsFinished) {
  const Clock::time_point t0{};
  EpisodeProgress p;
  p.begin(7, t0, kLimits);
  EXPECT_EQ(p.phase(), EpisodeProgress::Phase::AwaitingStart);
  p.on_status(status(7, EpisodeEvent::Started), t0 + 1s);
  p.update(t0 + 30s, false);  // past the start limit, within the finish limit from STARTED
  EXPECT_EQ(p.phase(), EpisodeProgress::Phase::Flying);
  p.on_status(status(7, EpisodeEvent::Finished), t0 + 35s);
  p.update(t0 + 35s, false);
  EXPECT_EQ(p.phase(), EpisodeProgress::Phase::Collecting) << "samples still arriving";
  p.update(t0 + 36s, true);
  ASSERT_TRUE(p.done());
  EXPECT_EQ(p.ending(), EpisodeProgress::Ending::Finished);
  ASSERT_TRUE(p.finished());
  EXPECT_EQ(p.finished()->episode_id, 7U);
}

TEST(EpisodeProgress, TheRequestIsDueAgainEverySecondUntilPhysicsReportsIt) {
  const Clock::time_point t0{};
  EpisodeProgress p;
  p.begin(7, t0, kLimits);
  EXPECT_FALSE(p.resend_due(t0 + 999ms));
  EXPECT_EQ(p.deadline(), t0 + 1s) << "a waiting requester wakes for the resend";
  EXPECT_TRUE(p.resend_due(t0 + 1s));
  EXPECT_FALSE(p.resend_due(t0 + 1500ms)) << "once per period";
  EXPECT_TRUE(p.resend_due(t0 + 2100ms));
  p.on_status(status(8, EpisodeEvent::Started), t0 + 2200ms);
  EXPECT_TRUE(p.resend_due(t0 + 3200ms)) << "another episode's STARTED is not ours";
  p.on_status(status(7, EpisodeEvent::Started), t0 + 3300ms);
  EXPECT_FALSE(p.resend_due(t0 + 10s)) << "started: never again";
  EXPECT_EQ(p.deadline(), t0 + 3300ms + 40s);
  EpisodeProgress rejected;
  rejected.begin(9, t0, kLimits);
  rejected.on_status(status(9, EpisodeEvent::Finished), t0 + 100ms);  // FINISHED without STARTED (rejected)
  EXPECT_FALSE(rejected.resend_due(t0 + 5s));
  EpisodeProgress never;
  never.begin(10, t0, {20s, 40s, 2s, Clock::duration::zero()});
  EXPECT_FALSE(never.resend_due(t0 + 10s)) << "a zero period turns resending off";
}

TEST(EpisodeProgress, TheGraceEndsCollectingWithTheStatusEvenIfSamplesAreMissing) {
  const Clock::time_point t0{};
  EpisodeProgress p;
  p.begin(7, t0, kLimits);
  p.on_status(status(7, EpisodeEvent::Finished), t0 + 1s);  // FINISHED without STARTED seen
  p.update(t0 + 2s, false);
  EXPECT_FALSE(p.done());
  p.update(t0 + 3s, false);
  ASSERT_TRUE(p.done());
  EXPECT_EQ(p.ending(), EpisodeProgress::Ending::Finished);
  EXPECT_TRUE(p.finished());
}

TEST(EpisodeProgress, NoStartInTimeIsNotStartedAndNoFinishInTimeIsLost) {
  const Clock::time_point t0{};
  EpisodeProgress p;
  p.begin(7, t0, kLimits);
  p.update(t0 + 19s, false);
  EXPECT_FALSE(p.done());
  p.update(t0 + 20s, false);
  EXPECT_EQ(p.ending(), EpisodeProgress::Ending::NotStarted);
  p.begin(8, t0, kLimits);
  p.on_status(status(8, EpisodeEvent::Started), t0 + 1s);
  p.update(t0 + 41s, false);
  ASSERT_TRUE(p.done());
  EXPECT_EQ(p.ending(), EpisodeProgress::Ending::Lost);
  EXPECT_FALSE(p.finished());
}

TEST(EpisodeProgress, IgnoresOtherEpisodesAndReportsAfterTheEnd) {
  const Clock::time_point t0{};
  EpisodeProgress p;
  p.on_status(status(7, EpisodeEvent::Started), t0);
  EXPECT_EQ(p.phase(), EpisodeProgress::Phase::Idle) << "nothing requested yet";
  p.begin(7, t0, kLimits);
  p.on_status(status(6, EpisodeEvent::Finished), t0 + 1s);
  p.on_status(status(8, EpisodeEvent::Started), t0 + 1s);
  EXPECT_EQ(p.phase(), EpisodeProgress::Phase::AwaitingStart);
  p.on_status(status(7, EpisodeEvent::Finished), t0 + 2s);
  p.update(t0 + 2s, true);
  ASSERT_TRUE(p.done());
  EpisodeStatus late = status(7, EpisodeEvent::Finished);
  late.steps_completed = 99;
  p.on_status(late, t0 + 3s);
  EXPECT_NE(p.finished()->steps_completed, 99U) << "a duplicate after the end changes nothing";
  EXPECT_EQ(p.deadline(), t0 + 4s);
}

}  // namespace
}  // namespace spikeservo
