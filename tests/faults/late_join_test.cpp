// Fault suite, late joiners and restarts while the others run: a service that (re)joins gets the
// latched topics (SnnWeights, SourceSelect) and re-matches its peers, and the next episode is
// normal. Real binaries started by deploy/up.sh.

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

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using testing::ServiceSet;
using testing::TestClient;
namespace wire = spikeservo::msg;

bool log_shows(const ServiceSet& s, const std::string& svc, const std::string& what, std::chrono::seconds timeout = 20s) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (s.log(svc).find(what) != std::string::npos) return true;
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

TEST(FaultSuite, SnnInferenceStartedAfterTheWeightsWerePublishedFliesThemFromTheLatchedTopic) {
  testing::TempDir dir;
  const auto weights = dir / "w.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 3 --out " +
                                 testing::shell_quote(weights.string())).exit_code, 0);
  const std::map<std::string, std::string> args{{"physics", "--set lockstep.await_features=true"}};
  ServiceSet services({"physics", "camera", "expert"}, args);
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  // Published while no snn_inference exists, as a learner would (latched, the writer stays).
  dds::Participant publisher(testing::participant_options(services.domain(), "spikeservo/publisher"));
  dds::Writer<wire::SnnWeightsPubSubType> writer(publisher, dds::topics::kSnnWeights);
  ASSERT_TRUE(writer.write(msgs::to_msg(snn::make_weights_packet(testing::read_bytes(weights), 42, 7, "before"))));

  const auto up = testing::start_services(services, {"physics", "camera", "expert", "snn_inference"}, args);
  ASSERT_EQ(up.exit_code, 0) << up.out << up.err;
  EXPECT_THAT(up.out, HasSubstr("started snn_inference"));
  ASSERT_TRUE(log_shows(services, "snn_inference", "accepted SnnWeights version 42")) << services.log("snn_inference");

  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3));
  ASSERT_TRUE(client.node_matched("snn_inference", dds::topics::kSnnTelemetry, true, 1));
  ASSERT_TRUE(client.writers_matched());
  const auto world = config::load_file<WorldConfig>(config_dir() / "world.yaml");
  constexpr std::uint32_t kId = 4711, kSteps = 40;
  ASSERT_TRUE(client.request(seeded_request(kId, 4, kSteps, world.task, CommandSource::Snn)));
  const auto done = client.finished(kId, 60s);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->missed_deadlines, 0U) << "snn_inference answered every step";
  std::vector<SnnTelemetrySample> telemetry;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (telemetry.size() < done->steps_completed && std::chrono::steady_clock::now() < deadline) {
    for (const auto& t : client.take_telemetry()) {
      if (t.episode_id == kId) telemetry.push_back(t);
    }
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_EQ(telemetry.size(), done->steps_completed);
  for (const auto& t : telemetry) EXPECT_EQ(t.weights_version, 42U) << "step " << t.step;
  EXPECT_THAT(services.log("snn_inference"), HasSubstr("episode 4711: now flying weights version 42"));
}

TEST(FaultSuite, AnExpertRestartedWhilePhysicsRunsRematchesAndTheNextEpisodeIsBitIdentical) {
  const auto world = config::load_file<WorldConfig>(config_dir() / "world.yaml");
  const auto physics = config::load_file<physics::PhysicsConfig>(config_dir() / "physics.yaml");
  const auto expert = config::load_file<expert::ExpertConfig>(config_dir() / "expert.yaml");
  ServiceSet services({"physics", "expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  const pid_t physics_pid = services.pid("physics"), old_expert = services.pid("expert");
  ASSERT_EQ(services.cli("episode --steps 30 --seed 1").exit_code, 0);
  ASSERT_TRUE(testing::sigkill(old_expert));
  const auto up = testing::start_services(services, {"physics", "expert"});
  ASSERT_EQ(up.exit_code, 0) << up.out << up.err;
  EXPECT_THAT(up.out, HasSubstr("started expert"));
  EXPECT_THAT(up.out, HasSubstr("physics already running"));
  EXPECT_NE(services.pid("expert"), old_expert);
  EXPECT_EQ(services.pid("physics"), physics_pid);

  TestClient client(services.domain());
  ASSERT_TRUE(client.writers_matched());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 2));
  const EpisodeRequest req = seeded_request(5151, 13, 150, world.task);
  ASSERT_TRUE(client.request(req));
  std::vector<VehicleState> states;
  while (auto s = client.next_state()) {
    if (s->episode_id != req.episode_id) continue;
    states.push_back(*s);
    if (s->terminal) break;
  }
  const auto done = client.finished(req.episode_id);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->outcome, EpisodeOutcome::Completed);
  EXPECT_EQ(done->missed_deadlines, 0U);
  harness::InProcessHarness h(world, physics, expert);
  const auto ref = h.run(req);
  ASSERT_EQ(states.size(), ref.states.size());
  for (std::size_t i = 0; i < states.size(); ++i) testing::expect_bit_identical(states[i], ref.states[i]);
}

TEST(FaultSuite, APhysicsRestartedWhileTheOthersRunAppliesTheLatchedSourceSelection) {
  // Nobody answers as EXTERNAL here: an episode that keeps the selection ends source_lost. The
  // deadline is short enough that ten misses cost 2.5 s, and long enough (1,000 times a lockstep
  // step on an idle machine, docs/benchmarks.md) that the expert's episode at the end misses none
  // under load.
  const std::map<std::string, std::string> args{
      {"physics", "--set lockstep.command_deadline_s=0.25 --set lockstep.source_lost_after_missed_steps=10"}};
  ServiceSet services({"physics", "expert"}, args);
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kSourceSelect, false, 1));
  ASSERT_TRUE(client.select(SourceSelect{CommandSource::External, 0, SourceSelect::kNextStep, "fault test"}));
  const pid_t expert_pid = services.pid("expert");
  ASSERT_TRUE(testing::sigkill(services.pid("physics")));
  const auto up = testing::start_services(services, {"physics", "expert"}, args);
  ASSERT_EQ(up.exit_code, 0) << up.out << up.err;
  EXPECT_THAT(up.out, HasSubstr("started physics"));
  EXPECT_EQ(services.pid("expert"), expert_pid) << "the expert kept running";
  ASSERT_TRUE(log_shows(services, "physics", "source external selected between episodes")) << services.log("physics");

  const auto r = services.cli("episode --steps 40 --seed 2 --source none --set connect_timeout_s=30", 60s);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  const auto j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.out << r.err;
  EXPECT_EQ(j["status"], "source_lost") << "the restarted physics waited for the latched EXTERNAL source";
  EXPECT_EQ(j["steps"], 10);
  // And the expert, selected again, flies the next episode normally.
  const auto e = services.cli("episode --steps 40 --seed 2 --source expert --set connect_timeout_s=30", 60s);
  EXPECT_EQ(e.exit_code, 0) << e.out << e.err;
  const auto k = nlohmann::json::parse(e.out, nullptr, false);
  ASSERT_FALSE(k.is_discarded());
  EXPECT_EQ(k["status"], "completed");
  EXPECT_EQ(k["missed_deadlines"], 0);
}

}  // namespace
}  // namespace spikeservo
