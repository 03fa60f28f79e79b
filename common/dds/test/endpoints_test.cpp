#include "domain_test_fixture.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/testing/shm_files.hpp"

#include <gtest/gtest.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/NodeStatusPubSubTypes.h>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <initializer_list>
#include <memory>
#include <thread>

namespace spikeservo::dds {
namespace {

using namespace std::chrono_literals;
namespace wire = spikeservo::msg;

using EndpointsTest = DomainTest;

TEST_F(EndpointsTest, StreamWritersHeartbeatOnTheirPeriodOnlyNotWithEverySample) {
  // The heartbeat on every sample cost every matched reader wake-ups each step (docs/architecture.md).
  // Each per-step topic's writer as the services make it, from the topic table.
  Participant a(options("a"));
  Writer<wire::StatePubSubType> state(a, topics::kState);
  Writer<wire::CommandPubSubType> command(a, topics::kCommand);
  Writer<wire::FeaturesPubSubType> features(a, topics::kFeatures);
  Writer<wire::SnnTelemetryPubSubType> telemetry(a, topics::kSnnTelemetry);
  for (WriterBase* w : std::initializer_list<WriterBase*>{&state, &command, &features, &telemetry}) {
    const auto q = w->get().get_qos().reliable_writer_qos();
    EXPECT_TRUE(q.disable_heartbeat_piggyback) << w->topic_name();
    EXPECT_EQ(q.times.heartbeatPeriod.seconds, 0) << w->topic_name();
    EXPECT_EQ(q.times.heartbeatPeriod.nanosec, 50'000'000U) << w->topic_name();
  }
}

TEST_F(EndpointsTest, StreamSamplesArriveInOrderAndWakeTheWaitSet) {
  Participant a(options("a")), b(options("b"));
  Writer<wire::CommandPubSubType> writer(a, "rt/test/command", qos::kStream);
  Reader<wire::CommandPubSubType> reader(b, "rt/test/command", qos::kStream);
  ASSERT_TRUE(writer.wait_for_matched(1, 5s));
  ASSERT_TRUE(reader.wait_for_matched(1, 5s));

  WaitSet ws;
  ws.attach(reader.data_condition());
  EXPECT_FALSE(ws.wait(20ms)) << "nothing written yet";

  constexpr std::uint32_t kN = 200;
  for (std::uint32_t k = 0; k < kN; ++k) {
    wire::Command c;
    c.step(k);
    c.v_w().x(0.001 * k);
    ASSERT_TRUE(writer.write(c));
  }
  std::uint32_t expected = 0;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (expected < kN && std::chrono::steady_clock::now() < deadline) {
    ws.wait(100ms);
    wire::Command c;
    while (reader.take(c)) {
      ASSERT_EQ(c.step(), expected);
      ASSERT_EQ(c.v_w().x(), 0.001 * expected);
      ++expected;
    }
  }
  EXPECT_EQ(expected, kN);
}

TEST_F(EndpointsTest, ARecorderGetsTheStreamWrittenBeforeItMatchedAndALockstepReaderDoesNot) {
  Participant a(options("writer"));
  Writer<wire::CommandPubSubType> writer(a, "rt/test/command", qos::kStream);
  constexpr std::uint32_t kEarly = 20;
  for (std::uint32_t k = 0; k < kEarly; ++k) {
    wire::Command c;
    c.step(k);
    ASSERT_TRUE(writer.write(c));
  }
  Participant b(options("late"));
  Reader<wire::CommandPubSubType> recorder(b, "rt/test/command", qos::kRecorder);
  Reader<wire::CommandPubSubType> lockstep(b, "rt/test/command", qos::kStream);
  ASSERT_TRUE(writer.wait_for_matched(2, 5s));
  std::uint32_t got = 0;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  wire::Command c;
  while (got < kEarly && std::chrono::steady_clock::now() < deadline) {
    while (recorder.take(c)) {
      ASSERT_EQ(c.step(), got) << "in order, none missing";
      ++got;
    }
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(got, kEarly);
  EXPECT_FALSE(lockstep.take(c)) << "a lockstep reader is never replayed an earlier step";
  wire::Command next;
  next.step(kEarly);
  ASSERT_TRUE(writer.write(next));
  bool live = false;
  for (auto until = std::chrono::steady_clock::now() + 5s; !live && std::chrono::steady_clock::now() < until;) {
    live = lockstep.take(c);
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(live);
  EXPECT_EQ(c.step(), kEarly) << "it gets what is written after it matched";
}

// A flood of another writer's samples on a lockstep topic, as a hostile or broken participant
// would send: physics's Command reader must still get the active source's Command(k). The
// participants are in one process here, so Fast DDS's intraprocess shortcut is turned off: the
// services are separate processes and talk through the transport, which is what is tested.
class FloodTest : public EndpointsTest {
 protected:
  using CommandWriter = Writer<wire::CommandPubSubType>;
  using CommandReader = Reader<wire::CommandPubSubType>;
  static constexpr std::uint32_t kLegitStep = 4'000'000'000U;
  static constexpr std::uint32_t kFlood = 3000;

  FloodTest() {
    eprosima::fastrtps::LibrarySettingsAttributes settings;
    settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
  }

  struct Flood {
    explicit Flood(FloodTest& t, std::string_view role)
        : legit_p(t.options("legit")),
          flood_p(t.options("flood")),
          reader_p(t.options("reader")),
          legit(legit_p, "rt/test/flood", qos::kStream),
          flooder(flood_p, "rt/test/flood", qos::kStream),
          reader(reader_p, "rt/test/flood", role) {
      EXPECT_TRUE(legit.wait_for_matched(1, 10s) && flooder.wait_for_matched(1, 10s) && reader.wait_for_matched(2, 10s));
    }
    void write_legit() {
      wire::Command c;
      c.step(kLegitStep);
      EXPECT_TRUE(legit.write(c));
    }
    // `batch` > 0: waits for the reader's acknowledgement after every `batch` samples, so that
    // every sample reaches it (a burst can overflow the shared-memory port; the writer then
    // repairs only what its history still holds).
    void write_flood(std::uint32_t batch = 0) {
      wire::Command c;
      for (std::uint32_t k = 0; k < kFlood; ++k) {
        c.step(k);
        flooder.write(c);
        if (batch > 0 && (k + 1) % batch == 0) {
          EXPECT_TRUE(flooder.wait_for_acknowledgments(10s));
        }
      }
    }
    bool reader_full(std::chrono::seconds timeout = 10s) {
      const auto until = std::chrono::steady_clock::now() + timeout;
      while (reader.get().get_unread_count() < 1024 && std::chrono::steady_clock::now() < until) {
        std::this_thread::sleep_for(5ms);
      }
      return reader.get().get_unread_count() == 1024;
    }
    // Takes until the flood's last sample arrived (or 10 s): whether Command(k) was among them.
    // `legit_may_come_later`: Command(k) was refused by a full reader, and its writer sends it again
    // on its own heartbeat, which may come after the flood's last sample.
    bool drain_finds_legit(bool legit_may_come_later = false) {
      bool legit_taken = false;
      const auto until = std::chrono::steady_clock::now() + 10s;
      wire::Command c;
      while ((last_flood_step + 1 < kFlood || (legit_may_come_later && !legit_taken)) &&
             std::chrono::steady_clock::now() < until) {
        while (reader.take(c)) {
          if (c.step() == kLegitStep) {
            legit_taken = true;
          } else {
            EXPECT_TRUE(flood_taken == 0 || c.step() > last_flood_step) << "in order";
            last_flood_step = c.step();
            ++flood_taken;
          }
        }
        std::this_thread::sleep_for(5ms);
      }
      return legit_taken;
    }

    Participant legit_p, flood_p, reader_p;
    CommandWriter legit, flooder;
    CommandReader reader;
    std::uint32_t flood_taken = 0, last_flood_step = 0;
  };
};

TEST_F(FloodTest, AStreamReaderLosesAnUnreadCommandToAFloodOfLaterSamples) {
  // The control for the lockstep role below: KEEP_LAST 1024 evicts the oldest unread sample.
  Flood f(*this, qos::kStream);
  f.write_legit();
  ASSERT_TRUE(f.legit.wait_for_acknowledgments(10s));
  f.write_flood(100);
  EXPECT_FALSE(f.drain_finds_legit());
  EXPECT_EQ(f.flood_taken, 1024U);
}

TEST_F(FloodTest, ALockstepReaderKeepsAnUnreadCommandThroughAFlood) {
  Flood f(*this, qos::kLockstep);
  f.write_legit();
  ASSERT_TRUE(f.legit.wait_for_acknowledgments(10s)) << "the reader holds Command(k) before the flood";
  f.write_flood();
  ASSERT_TRUE(f.reader_full()) << "the flood filled the reader";
  EXPECT_TRUE(f.drain_finds_legit());
  EXPECT_EQ(f.last_flood_step, kFlood - 1) << "what the full reader refused came again once it had room";
}

TEST_F(FloodTest, ACommandWrittenWhileALockstepReaderIsFullArrivesOnceItIsDrained) {
  Flood f(*this, qos::kLockstep);
  f.write_flood();
  ASSERT_TRUE(f.reader_full());
  f.write_legit();  // refused for now: the reader is full
  EXPECT_TRUE(f.drain_finds_legit(true));
}

TEST_F(EndpointsTest, LatchedValueReachesALateJoiner) {
  Participant a(options("a"));
  Writer<wire::SourceSelectPubSubType> writer(a, topics::kSourceSelect);
  wire::SourceSelect first, second;
  first.source(1);
  second.source(3);
  writer.write(first);
  writer.write(second);

  Participant b(options("late"));
  Reader<wire::SourceSelectPubSubType> reader(b, topics::kSourceSelect, {}, qos::kLatched);
  WaitSet ws;
  ws.attach(reader.data_condition());
  wire::SourceSelect got;
  bool received = false;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (!received && std::chrono::steady_clock::now() < deadline) {
    ws.wait(100ms);
    received = reader.take(got);
  }
  ASSERT_TRUE(received);
  EXPECT_EQ(got.source(), 3) << "only the newest value is latched";
  EXPECT_FALSE(reader.take(got));
}

// An endpoint whose matched count is whatever `count` says at the moment it is asked.
class FakeEndpoint final : public EndpointInfo {
 public:
  explicit FakeEndpoint(std::function<int()> count) : count_(std::move(count)) {}
  [[nodiscard]] const std::string& topic_name() const override { return topic_; }
  [[nodiscard]] bool is_writer() const override { return false; }
  [[nodiscard]] int matched_count() const override { return count_(); }
  [[nodiscard]] std::vector<std::string> matched_participants() const override { return {}; }

 private:
  std::function<int()> count_;
  std::string topic_ = "rt/test/fake";
};

TEST(SettledMatchesTest, AMatchDuringTheWindowRestartsIt) {
  const auto t0 = std::chrono::steady_clock::now();
  const FakeEndpoint still([] { return 1; });
  const FakeEndpoint late([&] { return std::chrono::steady_clock::now() - t0 < 200ms ? 1 : 2; });
  ASSERT_TRUE(wait_for_settled_matches({&still, &late}, 300ms, 5s, [] { return true; }));
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(took, 500ms) << "the second match at 200 ms starts a new 300 ms window";
  EXPECT_LT(took, 3s);
}

TEST(SettledMatchesTest, EndpointsThatNeverSettleGiveUpAtTheLimit) {
  int n = 0;
  const FakeEndpoint churning([&] { return ++n; });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(wait_for_settled_matches({&churning}, 300ms, 400ms, [] { return true; }));
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(took, 400ms);
  EXPECT_LT(took, 3s);
}

TEST(SettledMatchesTest, AStopRequestEndsTheWaitAtOnce) {
  const FakeEndpoint still([] { return 1; });
  int ticks = 0;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(wait_for_settled_matches({&still}, 5s, 10s, [&] { return ++ticks < 3; }));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  EXPECT_EQ(ticks, 3);
}

TEST_F(EndpointsTest, NodeStatusReportsItsParticipantAndWhichParticipantsEachEndpointMatched) {
  Participant a(options("a")), b(options("b"));
  ASSERT_EQ(a.id().size(), 24U);
  ASSERT_NE(a.id(), b.id());
  Writer<wire::CommandPubSubType> writer(a, "rt/test/command", qos::kStream);
  NodeStatusReporter reporter(a, "node_a");
  reporter.track(writer);
  Reader<wire::CommandPubSubType> peer(b, "rt/test/command", qos::kStream);
  Reader<wire::NodeStatusPubSubType> status(b, topics::kNodeStatus, {}, qos::kLatched);
  ASSERT_TRUE(writer.wait_for_matched(1, 5s));
  ASSERT_TRUE(status.wait_for_matched(1, 5s));
  reporter.set_state(NodeState::Idle);
  reporter.publish_now();

  wire::NodeStatus got;
  bool received = false;
  for (int i = 0; i < 250 && !received; ++i) {
    std::this_thread::sleep_for(20ms);
    while (status.take(got)) received = got.state() == static_cast<std::uint8_t>(NodeState::Idle);
  }
  ASSERT_TRUE(received);
  EXPECT_EQ(got.node(), "node_a");
  ASSERT_EQ(got.endpoints().size(), 1U);
  EXPECT_EQ(got.endpoints()[0].topic(), "rt/test/command");
  EXPECT_TRUE(got.endpoints()[0].is_writer());
  EXPECT_EQ(got.endpoints()[0].matched(), 1U);
  EXPECT_EQ(got.participant(), a.id());
  ASSERT_EQ(got.endpoints()[0].matched_participants().size(), 1U);
  EXPECT_EQ(got.endpoints()[0].matched_participants()[0], b.id()) << "the reader's participant, not the writer's own";
}

TEST_F(EndpointsTest, MatchedParticipantsFollowMatchesAndUnmatches) {
  Participant a(options("a")), b(options("b")), c(options("c"));
  Writer<wire::CommandPubSubType> writer(a, "rt/test/command", qos::kStream);
  Reader<wire::CommandPubSubType> from_b(b, "rt/test/command", qos::kStream);
  auto from_c = std::make_unique<Reader<wire::CommandPubSubType>>(c, "rt/test/command", qos::kStream);
  // Two readers in b: b is listed once.
  Reader<wire::CommandPubSubType> second_from_b(b, "rt/test/command", qos::kStream);
  std::vector<std::string> want{b.id(), c.id()};
  std::sort(want.begin(), want.end());
  const auto eventually = [](const auto& done) {
    const auto deadline = std::chrono::steady_clock::now() + 20s;  // discovery on a loaded machine
    while (!done() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
    return done();
  };
  EXPECT_TRUE(eventually([&] { return writer.matched_count() == 3 && writer.matched_participants() == want; }))
      << writer.matched_count() << " matched";
  EXPECT_TRUE(eventually([&] { return from_b.matched_participants() == std::vector<std::string>{a.id()}; }));
  from_c.reset();
  EXPECT_TRUE(eventually([&] {
    return writer.matched_count() == 2 && writer.matched_participants() == std::vector<std::string>{b.id()};
  })) << writer.matched_count() << " matched";
}

TEST_F(EndpointsTest, DestroyingParticipantsLeavesNoSharedMemoryBehind) {
  std::set<std::string> ours;
  {
    Participant a(options("a")), b(options("b"));
    Writer<wire::CommandPubSubType> writer(a, "rt/test/command", qos::kStream);
    Reader<wire::CommandPubSubType> reader(b, "rt/test/command", qos::kStream);
    ASSERT_TRUE(writer.wait_for_matched(1, 5s));
    writer.write(wire::Command{});
    ours = testing::fastdds_shm_files_mapped_by(getpid());
    ASSERT_FALSE(ours.empty()) << "the default profile uses shared memory";
    for (const auto& f : ours) EXPECT_EQ(f.find("fast_datasharing"), std::string::npos) << "data-sharing must be off";
  }
  // Fast DDS may keep unlinked segments mapped until exit; what matters is that the files are gone.
  for (const auto& f : testing::existing_shm_files(ours)) ADD_FAILURE() << "left behind: /dev/shm/" << f;
}

TEST_F(EndpointsTest, UnknownProfileIsAClearError) {
  ParticipantOptions o = options("x");
  o.profile = "no_such_profile";
  try {
    Participant p(o);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no participant profile 'no_such_profile'"), std::string::npos);
  }
}

TEST_F(EndpointsTest, LoopbackUdpProfileAlsoConnects) {
  ParticipantOptions oa = options("a"), ob = options("b");
  oa.profile = ob.profile = "spikeservo_loopback_udp";
  Participant a(oa), b(ob);
  Writer<wire::CommandPubSubType> writer(a, "rt/test/command", qos::kStream);
  Reader<wire::CommandPubSubType> reader(b, "rt/test/command", qos::kStream);
  ASSERT_TRUE(writer.wait_for_matched(1, 5s));
  ASSERT_TRUE(reader.wait_for_matched(1, 5s));
  wire::Command c;
  c.step(77);
  writer.write(c);
  wire::Command got;
  bool received = false;
  for (int i = 0; i < 250 && !received; ++i) {
    std::this_thread::sleep_for(10ms);
    received = reader.take(got);
  }
  ASSERT_TRUE(received);
  EXPECT_EQ(got.step(), 77U);
}

}  // namespace
}  // namespace spikeservo::dds
