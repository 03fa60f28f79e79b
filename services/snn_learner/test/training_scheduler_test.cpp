#include "spikeservo/snn_learner/training_scheduler.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

namespace spikeservo::learner {
namespace {

// A fake run: a worker's result is a function of the plan and the weights it flew (as a real
// episode is), and "training" folds results into a digest in the order they are handled and
// publishes a new version after each. Whatever the workers' finishing order, a correct scheduler
// gives the same digest, the same pins and the same training order.
struct FakeResult {
  std::uint32_t index = 0;
  std::uint32_t flew_version = 0;
};

struct Outcome {
  std::vector<std::uint32_t> trained_order;
  std::vector<std::uint32_t> pins;  // by index
  std::uint64_t digest = 1469598103934665603ULL;
  std::size_t max_in_flight = 0;
};

std::uint64_t fold(std::uint64_t h, const FakeResult& r) {
  h ^= (static_cast<std::uint64_t>(r.index) << 32) | r.flew_version;
  return h * 1099511628211ULL;
}

// N fake workers; each step, one random busy worker finishes (seeded: the finishing order).
// `retry_every`: every k-th handled result is judged Retry once; `lose`: the index whose first
// flight is lost with its worker.
Outcome simulate(std::uint32_t workers, std::uint32_t episodes, std::uint64_t order_seed, std::uint32_t retry_every = 0,
                 std::int64_t lose = -1) {
  std::uint32_t version = 1;  // announced at the start
  TrainingScheduler<FakeResult> s(workers, 0, episodes, version);
  Outcome out;
  out.pins.assign(episodes, 0);
  std::vector<Assignment> busy;
  std::mt19937_64 order(order_seed);
  std::vector<bool> retried(episodes, false), lost(episodes, false);
  std::uint32_t handled_count = 0;
  while (!s.done()) {
    while (busy.size() < workers) {
      const auto a = s.next();
      if (!a) break;
      if (out.pins[a->index] != 0) {
        EXPECT_EQ(out.pins[a->index], a->weights_version) << "a re-run keeps its pin";
      }
      out.pins[a->index] = a->weights_version;
      busy.push_back(*a);
    }
    out.max_in_flight = std::max(out.max_in_flight, s.in_flight());
    if (busy.empty()) {
      ADD_FAILURE() << "stalled at " << s.next_to_handle();
      break;
    }
    const std::size_t k = order() % busy.size();
    const Assignment a = busy[k];
    busy.erase(busy.begin() + static_cast<std::ptrdiff_t>(k));
    if (static_cast<std::int64_t>(a.index) == lose && !lost[a.index]) {
      lost[a.index] = true;
      s.lost(a.index);
    } else {
      s.finished(a.index, FakeResult{a.index, a.weights_version});
    }
    while (auto r = s.ready()) {
      const std::uint32_t i = r->first;
      if (retry_every != 0 && i % retry_every == retry_every - 1 && !retried[i]) {
        retried[i] = true;
        s.retry();
        continue;
      }
      out.trained_order.push_back(i);
      out.digest = fold(out.digest, r->second);
      ++handled_count;
      s.handled(++version);
    }
  }
  EXPECT_EQ(handled_count, episodes);
  return out;
}

TEST(TrainingScheduler, TrainsInIndexOrderWhateverOrderTheWorkersFinishIn) {
  const Outcome ref = simulate(3, 40, 1);
  for (std::uint32_t i = 0; i < 40; ++i) ASSERT_EQ(ref.trained_order[i], i);
  for (std::uint64_t seed = 2; seed < 30; ++seed) {
    const Outcome o = simulate(3, 40, seed);
    EXPECT_EQ(o.trained_order, ref.trained_order) << seed;
    EXPECT_EQ(o.pins, ref.pins) << seed;
    EXPECT_EQ(o.digest, ref.digest) << seed;
  }
}

TEST(TrainingScheduler, PinsPlanIToTheVersionCurrentAfterEpisodeIMinusN) {
  // One version per handled episode, starting from 1: after handling j the version is j + 2.
  for (std::uint32_t n : {1U, 2U, 4U}) {
    const Outcome o = simulate(n, 20, 7);
    for (std::uint32_t i = 0; i < 20; ++i) {
      const std::uint32_t expected = i < n ? 1U : (i - n) + 2U;
      EXPECT_EQ(o.pins[i], expected) << "N " << n << " plan " << i;
    }
  }
}

TEST(TrainingScheduler, OneWorkerFliesTheVersionPublishedAfterThePreviousEpisode) {
  const Outcome o = simulate(1, 10, 3);
  for (std::uint32_t i = 1; i < 10; ++i) EXPECT_EQ(o.pins[i], o.pins[i - 1] + 1) << i;
  EXPECT_EQ(o.max_in_flight, 1U);
}

TEST(TrainingScheduler, NeverHasMoreThanNPlansInFlight) {
  for (std::uint32_t n : {1U, 2U, 3U, 5U}) {
    EXPECT_LE(simulate(n, 30, 11 + n).max_in_flight, n) << n;
    EXPECT_EQ(simulate(n, 30, 11 + n).max_in_flight, n) << "the window is used: " << n;
  }
}

TEST(TrainingScheduler, ARetriedPlanRunsAgainWithItsPinAndTrainingStaysInOrder) {
  const Outcome clean = simulate(3, 24, 5);
  for (std::uint64_t seed = 1; seed < 10; ++seed) {
    const Outcome o = simulate(3, 24, seed, 4);
    EXPECT_EQ(o.trained_order, clean.trained_order) << seed;
    EXPECT_EQ(o.pins, clean.pins) << seed;
    EXPECT_EQ(o.digest, clean.digest) << seed;
  }
}

TEST(TrainingScheduler, APlanWhoseWorkerDiedRunsAgainAndNothingIsTrainedTwiceOrLost) {
  const Outcome clean = simulate(3, 24, 5);
  for (std::int64_t lose : {0, 7, 23}) {
    const Outcome o = simulate(3, 24, 9, 0, lose);
    EXPECT_EQ(o.trained_order, clean.trained_order) << lose;
    EXPECT_EQ(o.pins, clean.pins) << lose;
    EXPECT_EQ(o.digest, clean.digest) << lose;
  }
}

TEST(TrainingScheduler, AResumedRunPinsTheSameVersionsAsAnUninterruptedOne) {
  constexpr std::uint32_t kN = 3, kEpisodes = 20, kCut = 9;
  const Outcome whole = simulate(kN, kEpisodes, 4);
  // Run to kCut handled, keep what a checkpoint keeps, and start a new scheduler from it.
  std::uint32_t version = 1;
  TrainingScheduler<FakeResult> first(kN, 0, kEpisodes, version);
  while (first.next_to_handle() < kCut) {
    while (auto a = first.next()) first.finished(a->index, FakeResult{a->index, a->weights_version});
    while (first.next_to_handle() < kCut) {
      const auto r = first.ready();
      if (!r) break;
      first.handled(++version);
    }
  }
  const std::vector<std::uint32_t> kept = first.recent_versions();
  ASSERT_EQ(kept.size(), kN);
  TrainingScheduler<FakeResult> resumed(kN, kCut, kEpisodes, version, kept);
  std::vector<std::uint32_t> pins;
  while (!resumed.done()) {
    while (auto a = resumed.next()) {
      pins.push_back(a->weights_version);
      EXPECT_EQ(a->weights_version, whole.pins[a->index]) << a->index;
      resumed.finished(a->index, FakeResult{a->index, a->weights_version});
    }
    while (resumed.ready()) resumed.handled(++version);
  }
  EXPECT_EQ(pins.size(), kEpisodes - kCut);
}

TEST(TrainingScheduler, IgnoresAReportForAPlanThatIsNotInFlight) {
  TrainingScheduler<FakeResult> s(2, 0, 4, 1);
  const auto a = s.next();
  ASSERT_TRUE(a);
  s.finished(3, FakeResult{3, 9});  // never assigned
  EXPECT_FALSE(s.ready());
  s.finished(a->index, FakeResult{a->index, a->weights_version});
  s.finished(a->index, FakeResult{a->index, 99});  // a duplicate
  const auto r = s.ready();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->second.flew_version, a->weights_version);
  EXPECT_FALSE(s.ready()) << "no second result before the verdict";
}

}  // namespace
}  // namespace spikeservo::learner
