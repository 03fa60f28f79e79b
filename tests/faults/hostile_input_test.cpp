// Fault suite, hostile input: thousands of seeded random messages on every topic, and wrong-id,
// duplicate and out-of-order commands during an episode. What must hold: every service process
// is still alive, and episodes flown afterwards are bit-identical to the same episodes flown
// before (expert and SNN, Features included). Real binaries started by deploy/up.sh.

#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"
#include "spikeservo/testing/fuzz.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/test_client.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using testing::ServiceSet;
using testing::TestClient;
namespace wire = spikeservo::msg;

const std::vector<std::string> kServices{"physics", "camera", "expert", "snn_inference"};
constexpr std::size_t kPerTopic = 2000;  // hostile samples per topic
constexpr std::uint64_t kFuzzSeed = 20261214;

struct Flight {
  std::vector<VehicleState> states;
  std::vector<FeatureVector> features;
  std::optional<EpisodeStatus> status;
};

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// Physics waits for the camera (as in training), so Features are part of every step.
class FaultSuiteStorm : public ::testing::Test {
 protected:
  FaultSuiteStorm()
      : world_(config::load_file<WorldConfig>(config_dir() / "world.yaml")),
        weights_(init_weights(dir_ / "w.safetensors")),
        services_(kServices, {{"physics", "--set lockstep.await_features=true"},
                              {"snn_inference", "--weights " + weights_.string()}}) {}

  static std::filesystem::path init_weights(const std::filesystem::path& out) {
    testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 5 --out " + testing::shell_quote(out.string()));
    return out;
  }

  void SetUp() override {
    ASSERT_TRUE(std::filesystem::exists(weights_));
    ASSERT_TRUE(services_.ok()) << services_.up_result().out << services_.up_result().err;
    client_ = std::make_unique<TestClient>(services_.domain());
    ASSERT_TRUE(client_->physics_matched(dds::topics::kState, true, 3)) << "camera, expert, the test";
    ASSERT_TRUE(client_->writers_matched());
    ASSERT_TRUE(client_->node_matched("camera", dds::topics::kFeatures, true, 3)) << "physics, snn_inference, the test";
    for (const auto& s : kServices) pids_[s] = services_.pid(s);
  }

  Flight fly(std::uint32_t id, std::uint64_t seed, std::uint32_t steps, CommandSource source) {
    Flight f;
    EXPECT_TRUE(client_->request(seeded_request(id, seed, steps, world_.task, source)));
    // next_state() is empty for a malformed State too (the storm's), so the loop runs on a deadline.
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto s = client_->next_state(1000ms);
      if (!s || s->episode_id != id) continue;
      f.states.push_back(*s);
      if (s->terminal) break;
    }
    f.status = client_->finished(id);
    while (f.features.size() < steps) {
      const auto x = client_->next_features(5000ms);
      if (!x) break;
      if (x->episode_id == id) f.features.push_back(*x);
    }
    return f;
  }

  static void expect_same_flight(const Flight& after, const Flight& before) {
    ASSERT_TRUE(before.status && after.status);
    EXPECT_EQ(after.status->outcome, before.status->outcome);
    EXPECT_EQ(after.status->missed_deadlines, 0U);
    ASSERT_EQ(after.states.size(), before.states.size());
    for (std::size_t i = 0; i < before.states.size(); ++i) {
      VehicleState b = before.states[i];
      b.episode_id = after.states[i].episode_id;  // the same request, flown under another id
      testing::expect_bit_identical(after.states[i], b);
    }
    ASSERT_EQ(after.features.size(), before.features.size());
    for (std::size_t i = 0; i < before.features.size(); ++i) {
      const FeatureVector &a = after.features[i], &b = before.features[i];
      ASSERT_EQ(a.step, b.step);
      ASSERT_EQ(std::memcmp(a.o.data(), b.o.data(), sizeof a.o), 0) << "features of step " << a.step;
      ASSERT_EQ(a.corners_px, b.corners_px) << a.step;
      ASSERT_EQ(a.visible, b.visible) << a.step;
      ASSERT_EQ(a.valid, b.valid) << a.step;
    }
  }

  void expect_all_alive(const std::string& when) {
    for (const auto& [svc, pid] : pids_) EXPECT_TRUE(testing::alive(pid)) << svc << " died " << when << ":\n" << services_.log(svc);
  }

  // Reference flights, the storm on `topics`, then the same flights again.
  void storm_and_compare(const std::vector<std::string>& topics) {
    const auto t0 = std::chrono::steady_clock::now();
    auto phase = [&](const char* what) {
      std::cout << "[fault] " << what << " at " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
                << " s" << std::endl;
    };
    const Flight expert_before = fly(1001, 7, 80, CommandSource::Expert);
    const Flight snn_before = fly(1002, 8, 60, CommandSource::Snn);
    ASSERT_TRUE(expert_before.status && snn_before.status);
    ASSERT_EQ(expert_before.status->outcome, EpisodeOutcome::Completed);
    ASSERT_EQ(expert_before.features.size(), 80U);

    phase("reference flights done");
    std::size_t sent = 0;
    {
      testing::HostilePublisher hostile(services_.domain(), kFuzzSeed + topics.size(), testing::read_bytes(weights_));
      for (const auto& t : topics) {
        const std::size_t n = hostile.storm(t, kPerTopic);
        EXPECT_EQ(n, kPerTopic) << t;
        std::cout << "[fault] topic " << t << ": " << n << " hostile samples\n";
        sent += n;
        phase(t.c_str());
      }
    }  // the hostile participant and its latched junk go away here
    ::testing::Test::RecordProperty("hostile_samples", static_cast<int>(sent));
    std::cout << "[fault] inputs tried: " << sent << " hostile samples on " << topics.size() << " topics\n";
    expect_all_alive("during the storm");

    // Whatever the storm queued (episode requests, selections scheduled for "the current
    // episode") plays out in one throwaway episode, which must end with a clear status.
    const Flight drain = fly(1003, 9, 80, CommandSource::Expert);
    phase("drain flight done");
    ASSERT_TRUE(drain.status) << "no EpisodeStatus(FINISHED) after the storm\n" << services_.log("physics");
    // snn_inference may have accepted a (valid) weights sample from the storm: give it its own back.
    ASSERT_TRUE(client_->publish_weights(snn::make_weights_packet(testing::read_bytes(weights_), 4000000000U, 0, "fault")));

    const Flight expert_after = fly(1004, 7, 80, CommandSource::Expert);
    expect_same_flight(expert_after, expert_before);
    const Flight snn_after = fly(1005, 8, 60, CommandSource::Snn);
    expect_same_flight(snn_after, snn_before);
    phase("flights after the storm done");
    expect_all_alive("after the storm");

    const auto st = services_.cli("status --json --set connect_timeout_s=30", 60s);
    EXPECT_EQ(st.exit_code, 0) << st.err;
    for (const auto& s : kServices) EXPECT_THAT(st.out, HasSubstr("\"node\":\"" + s + "\"")) << st.out;
  }

  testing::TempDir dir_{"spikeservo-fault-hostile"};
  WorldConfig world_;
  std::filesystem::path weights_;
  ServiceSet services_;
  std::unique_ptr<TestClient> client_;
  std::map<std::string, pid_t> pids_;
};

TEST_F(FaultSuiteStorm, ThousandsOfRandomStreamSamplesCrashNothingAndLaterEpisodesAreBitIdentical) {
  // Not CameraImage: only the evaluator and `spikeservo snapshot` read it, and neither runs here,
  // so a storm on it would reach nobody (the storm fails when no reader acknowledges).
  storm_and_compare({"state", "command", "features", "snn_telemetry"});
  const std::string camera = services_.log("camera");
  std::cout << "[fault] camera: " << count(camera, "non-finite pose") << " States flagged non-finite\n";
}

TEST_F(FaultSuiteStorm, ThousandsOfRandomControlSamplesCrashNothingAndLaterEpisodesAreBitIdentical) {
  storm_and_compare({"episode_request", "episode_status", "source_select", "snn_weights", "node_status"});
  const std::string physics = services_.log("physics"), inference = services_.log("snn_inference");
  std::cout << "[fault] physics rejected " << count(physics, "rejecting episode") << " requests; snn_inference rejected "
            << count(inference, "rejected SnnWeights") << " and accepted " << count(inference, "accepted SnnWeights")
            << " weights samples\n";
  EXPECT_GT(count(physics, "rejecting episode"), 0U);
  EXPECT_GT(count(inference, "rejected SnnWeights"), 0U);
}

// Commands that answer no open step (past steps, steps beyond the episode, other episodes, other
// sources, unknown source values), all with hostile values, sent at every step of an expert
// episode, `copies` times over: the episode is bit-identical to the in-process run, nothing is
// counted as rejected, and no deadline is missed. Before physics's lockstep readers kept every
// unread sample, such a flood evicted the expert's Command(k) from the reader's history under load
// (1 missed deadline in a full suite run; 2 of 6 runs at ten copies).
void flood_an_expert_episode(int copies) {
  const auto world = config::load_file<WorldConfig>(config_dir() / "world.yaml");
  const auto physics = config::load_file<physics::PhysicsConfig>(config_dir() / "physics.yaml");
  const auto expert = config::load_file<expert::ExpertConfig>(config_dir() / "expert.yaml");
  ServiceSet services({"physics", "expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  dds::Participant hostile_participant(testing::participant_options(services.domain(), "spikeservo/hostile"));
  dds::Writer<wire::CommandPubSubType> hostile(hostile_participant, dds::topics::kCommand);
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 2));
  ASSERT_TRUE(client.physics_matched(dds::topics::kCommand, false, 3)) << "expert, the test, the hostile writer";
  ASSERT_TRUE(client.writers_matched());

  constexpr std::uint32_t kId = 8080, kSteps = 300;
  testing::HostileValues h(kFuzzSeed);
  auto send = [&](std::uint32_t episode, std::uint32_t step, std::uint8_t source) {
    wire::Command m;
    testing::hostile::fill(m, h);  // hostile values everywhere, then the ids under test
    m.episode_id(episode);
    m.step(step);
    m.source(source);
    return hostile.write(m) ? 1 : 0;
  };
  constexpr std::uint8_t kExpert = 1, kSnn = 2, kExternal = 3;
  const EpisodeRequest req = seeded_request(kId, 12, kSteps, world.task);
  ASSERT_TRUE(client.request(req));
  std::vector<VehicleState> states;
  int sent = 0;
  while (auto s = client.next_state()) {
    if (s->episode_id != kId) continue;
    states.push_back(*s);
    if (s->terminal) break;
    const std::uint32_t k = s->step;
    for (int copy = 0; copy < copies; ++copy) {
      if (k > 0) sent += send(kId, k - 1, kExpert) + send(kId, k - 1, kExpert);  // duplicates of a past step
      if (k > 5) sent += send(kId, static_cast<std::uint32_t>(h.pick(k)), kExpert);  // out of order
      sent += send(kId, kSteps + static_cast<std::uint32_t>(h.pick(1u << 30)), kExpert);  // beyond the episode
      sent += send(kId, std::numeric_limits<std::uint32_t>::max(), kExpert);
      sent += send(kId, k + 1 + static_cast<std::uint32_t>(h.pick(20)), h.boolean() ? kSnn : kExternal);  // near future
      sent += send(kId, k, kExternal) + send(kId, k, kSnn);  // this step, not the active source
      sent += send(kId + 1 + static_cast<std::uint32_t>(h.pick(1000)), k, kExpert);  // other episodes
      sent += send(0, k, kExpert) + send(std::numeric_limits<std::uint32_t>::max(), k, kExpert);
      sent += send(kId, k, static_cast<std::uint8_t>(4 + h.pick(252)));  // no such source
    }
  }
  const auto done = client.finished(kId);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->outcome, EpisodeOutcome::Completed);
  EXPECT_EQ(done->missed_deadlines, 0U) << services.log("physics");
  EXPECT_EQ(done->rejected_commands, 0U) << "none of them answered the open step of the active source";
  ::testing::Test::RecordProperty("hostile_commands", sent);
  std::cout << "[fault] inputs tried: " << sent << " hostile commands during one " << kSteps << "-step episode\n";

  harness::InProcessHarness ref_harness(world, physics, expert);
  const auto ref = ref_harness.run(req);
  ASSERT_EQ(states.size(), ref.states.size());
  for (std::size_t i = 0; i < states.size(); ++i) testing::expect_bit_identical(states[i], ref.states[i]);
  EXPECT_TRUE(testing::alive(services.pid("physics")));
  EXPECT_TRUE(testing::alive(services.pid("expert")));
}

TEST(FaultSuite, WrongIdDuplicateAndOutOfOrderCommandsDuringAnExpertEpisodeLeaveItBitIdentical) {
  flood_an_expert_episode(1);
}

TEST(FaultSuite, TenTimesThatFloodStillMissesNoDeadlineAndLeavesTheEpisodeBitIdentical) {
  flood_an_expert_episode(10);
}

}  // namespace
}  // namespace spikeservo
