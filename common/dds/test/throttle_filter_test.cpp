#include "spikeservo/dds/throttle_filter.hpp"

#include "domain_test_fixture.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/topics.hpp"

#include <gtest/gtest.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <chrono>
#include <thread>
#include <vector>

namespace spikeservo::dds {
namespace {

using namespace std::chrono_literals;
namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;

TEST(ThrottleExpression, RoundTripsAPositiveIntervalAndRefusesAnythingElse) {
  EXPECT_EQ(parse_throttle_expression(throttle_expression(16666us)), 16666us);
  for (const char* bad : {"", "0", "-5", "12ms", " 12", "1.5", "99999999999999999999", "3600000001"}) {
    EXPECT_FALSE(parse_throttle_expression(bad).has_value()) << "'" << bad << "'";
  }
}

TEST(SampleThrottle, PassesTheFirstThenOnePerIntervalAndEveryMustPass) {
  SampleThrottle t(10ms);
  const Clock::time_point t0{1s};
  EXPECT_TRUE(t.pass(t0, false)) << "the first sample";
  EXPECT_FALSE(t.pass(t0 + 9ms, false));
  EXPECT_TRUE(t.pass(t0 + 9ms, true)) << "a sample that must pass";
  EXPECT_FALSE(t.pass(t0 + 18ms, false)) << "a must-pass sample restarts the interval";
  EXPECT_TRUE(t.pass(t0 + 19ms, false));
  EXPECT_FALSE(t.pass(t0 + 28ms, false));
  EXPECT_TRUE(t.pass(t0 + 40ms, false));
}

class ThrottledReaderTest : public DomainTest {
 protected:
  // Drains `reader` until `done` or a generous deadline (the machine may be loaded).
  template <class R, class Msg, class Done>
  static void drain(R& reader, std::vector<Msg>& got, Done done) {
    const auto deadline = Clock::now() + 10s;
    Msg m;
    while (!done() && Clock::now() < deadline) {
      while (reader.take(m)) got.push_back(m);
      std::this_thread::sleep_for(2ms);
    }
    while (reader.take(m)) got.push_back(m);
  }
};

TEST_F(ThrottledReaderTest, AThrottledReaderGetsAboutOneSamplePerIntervalAndAnUnthrottledOneAll) {
  Participant a(options("writer")), b(options("reader"));
  Writer<wire::CommandPubSubType> writer(a, "rt/test/command", qos::kStream);
  Reader<wire::CommandPubSubType> all(b, "rt/test/command", qos::kStream);
  Reader<wire::CommandPubSubType> throttled(b, "rt/test/command", qos::kStream, 50ms);
  ASSERT_TRUE(writer.wait_for_matched(2, 5s));
  ASSERT_TRUE(all.wait_for_matched(1, 5s));
  ASSERT_TRUE(throttled.wait_for_matched(1, 5s));
  std::this_thread::sleep_for(200ms);  // the writer has learnt the reader's filter

  constexpr std::uint32_t kN = 300;
  const auto start = Clock::now();
  for (std::uint32_t k = 0; k < kN; ++k) {
    wire::Command c;
    c.step(k);
    ASSERT_TRUE(writer.write(c));
    std::this_thread::sleep_for(1ms);
  }
  const auto elapsed = Clock::now() - start;
  std::vector<wire::Command> got_all, got_throttled;
  drain(all, got_all, [&] { return got_all.size() >= kN; });
  std::this_thread::sleep_for(200ms);  // whatever the throttled reader was sent has arrived too
  wire::Command c;
  while (throttled.take(c)) got_throttled.push_back(c);
  ASSERT_EQ(got_all.size(), kN) << "a reliable reader without the filter gets every sample";
  // At most one per 50 ms of writing, plus the first: a loaded machine only stretches the run.
  const auto bound = static_cast<std::size_t>(elapsed / 50ms) + 1;
  EXPECT_GE(got_throttled.size(), 2U);
  EXPECT_LE(got_throttled.size(), bound) << "over " << std::chrono::duration<double>(elapsed).count() << " s";
  EXPECT_EQ(got_throttled.front().step(), 0U) << "the first sample passes";
  for (std::size_t i = 1; i < got_throttled.size(); ++i) {
    EXPECT_GT(got_throttled[i].step(), got_throttled[i - 1].step()) << "in order";
  }
}

TEST_F(ThrottledReaderTest, AThrottledStateReaderAlwaysGetsAnEpisodesFirstAndTerminalStates) {
  Participant a(options("physics")), b(options("viewer"));
  Writer<wire::StatePubSubType> writer(a, topics::kState);
  Reader<wire::StatePubSubType> throttled(b, topics::kState, {}, qos::kViewer, 30s);
  ASSERT_TRUE(writer.wait_for_matched(1, 5s));
  ASSERT_TRUE(throttled.wait_for_matched(1, 5s));
  std::this_thread::sleep_for(200ms);

  // Two short episodes written well inside one interval: only their first and terminal States
  // are due, yet all four must arrive (the reader keeps one: take each before the next write).
  std::vector<wire::State> got;
  for (std::uint32_t episode : {7U, 8U}) {
    for (std::uint32_t k = 0; k <= 5; ++k) {
      wire::State s;
      s.episode_id(episode);
      s.step(k);
      s.terminal(k == 5);
      ASSERT_TRUE(writer.write(s));
      if (k == 0 || k == 5) {
        const std::size_t before = got.size();
        drain(throttled, got, [&] { return got.size() > before; });
        ASSERT_EQ(got.size(), before + 1) << "episode " << episode << " step " << k << " did not arrive";
      }
    }
  }
  ASSERT_EQ(got.size(), 4U) << "the steps between were inside the interval";
  EXPECT_EQ(got[0].step(), 0U);
  EXPECT_TRUE(got[1].terminal());
  EXPECT_EQ(got[2].episode_id(), 8U);
  EXPECT_EQ(got[2].step(), 0U);
  EXPECT_TRUE(got[3].terminal());
}

}  // namespace
}  // namespace spikeservo::dds
