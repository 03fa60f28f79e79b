// Another vendor's DDS against the real services: a Cyclone DDS C client (tests/interop), its
// types generated from idl/ by Cyclone's idlc, on the spikeservo_loopback_udp profile, as
// docs/interop.md tells a foreign user to join. The positions it decodes (the terminal State's,
// and EpisodeStatus's final one) are checked bit for bit against the in-process harness flying the
// same request, and every State of the episode must arrive.

#include "spikeservo/common/paths.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/expert/expert_config.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/physics/physics_config.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/subprocess.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>

#include <chrono>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using testing::ServiceSet;

constexpr const char* kProfile = "spikeservo_loopback_udp";

// Cyclone on loopback only, unicast discovery to 127.0.0.1 (docs/interop.md, "Discovery").
const char* kCycloneConfig =
    "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
    "<MaxAutoParticipantIndex>30</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers>"
    "</Discovery></Domain></CycloneDDS>";

class InteropTest : public ::testing::Test {
 protected:
  InteropTest()
      : world_(config::load_file<WorldConfig>(config_dir() / "world.yaml")),
        physics_(config::load_file<physics::PhysicsConfig>(config_dir() / "physics.yaml")),
        expert_(config::load_file<expert::ExpertConfig>(config_dir() / "expert.yaml")),
        services_({"physics", "expert"}, {}, {{"SPIKESERVO_DDS_PROFILE", kProfile}}) {}

  nlohmann::json cyclone(const std::string& args) {
    const std::string cmd = "CYCLONEDDS_URI=" + testing::shell_quote(kCycloneConfig) + " " +
                            (ServiceSet::build_dir() / "bin" / "spikeservo_cyclone_client").string() + " " + args +
                            " --domain " + std::to_string(services_.domain());
    const auto r = testing::run_command(cmd, 180s);
    EXPECT_EQ(r.exit_code, 0) << r.err << "\n--- physics log\n" << services_.log("physics");
    try {
      return nlohmann::json::parse(r.out);
    } catch (const std::exception&) {
      ADD_FAILURE() << "no JSON from the Cyclone client: " << r.out << r.err;
      return {};
    }
  }

  // The same request flown in this process: what the services must have computed.
  harness::EpisodeRecord in_process(const EpisodeRequest& r, bool external) {
    harness::InProcessHarness h(world_, physics_, expert_);
    if (external) {
      h.set_script(CommandSource::External, [](const VehicleState& st) {
        return std::vector<VelocityCommand>{{st.episode_id, st.step, CommandSource::External, {0.1, 0.0, 0.0}, 0.0}};
      });
    }
    return h.run(r);
  }

  static EpisodeRequest request(std::uint32_t id, CommandSource source) {
    EpisodeRequest r;
    r.episode_id = id;
    r.seed = 17;
    r.pose.p_W = {-1.5, 0.3, 0.85};
    r.num_steps = 150;
    r.source = source;
    return r;
  }

  static std::string args_of(const EpisodeRequest& r, const char* source) {
    return "episode --id " + std::to_string(r.episode_id) + " --steps " + std::to_string(r.num_steps) + " --seed " +
           std::to_string(r.seed) + " --pose -1.5 0.3 0.85 --source " + source;
  }

  static void expect_same_position(const nlohmann::json& v, const Eigen::Vector3d& p, const char* what) {
    ASSERT_EQ(v.size(), 3U) << what;
    for (int i = 0; i < 3; ++i) EXPECT_EQ(v[i].get<double>(), p[i]) << what << " [" << i << "]";
  }

  WorldConfig world_;
  physics::PhysicsConfig physics_;
  expert::ExpertConfig expert_;
  ServiceSet services_;
};

TEST_F(InteropTest, ACycloneDdsClientRequestsAnExpertEpisodeAndReadsEveryStateBitForBit) {
  ASSERT_TRUE(services_.ok()) << services_.up_result().err;
  const EpisodeRequest r = request(9101, CommandSource::Expert);
  const auto j = cyclone(args_of(r, "expert"));
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["states"], 151) << "States 0..149 and the terminal one, none lost";
  EXPECT_EQ(j["last_step"], 150);
  EXPECT_EQ(j["completed"], true);
  EXPECT_EQ(j["steps_completed"], 150);
  const auto rec = in_process(r, false);
  expect_same_position(j["terminal_p_w"], rec.status.final_p_W, "the terminal State, decoded by Cyclone");
  expect_same_position(j["final_p_w"], rec.status.final_p_W, "EpisodeStatus.final_p_w, decoded by Cyclone");
}

TEST_F(InteropTest, ACycloneDdsClientFliesAnExternalEpisodeStepByStep) {
  ASSERT_TRUE(services_.ok()) << services_.up_result().err;
  const EpisodeRequest r = request(9102, CommandSource::External);
  const auto j = cyclone(args_of(r, "external"));
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["completed"], true);
  EXPECT_EQ(j["missed_deadlines"], 0) << "every Command from Cyclone answered its State in time";
  EXPECT_GE(j["external_steps"].get<int>(), 150);
  const auto rec = in_process(r, true);
  expect_same_position(j["final_p_w"], rec.status.final_p_W, "flown by Cyclone's commands");
}

TEST_F(InteropTest, ACycloneDdsClientReadsTheLatchedSourceSelect) {
  ASSERT_TRUE(services_.ok()) << services_.up_result().err;
  dds::ParticipantOptions o;
  o.domain_id = services_.domain();
  o.profile = kProfile;
  o.name = "spikeservo/test";
  dds::Participant p(o);
  dds::Writer<msg::SourceSelectPubSubType> writer(p, dds::topics::kSourceSelect);
  ASSERT_TRUE(writer.wait_for_matched(1, 30s)) << "physics";
  ASSERT_TRUE(writer.write(msgs::to_msg(SourceSelect{CommandSource::Snn, 0, SourceSelect::kNextStep, "interop-test"})));
  const auto j = cyclone("select");  // joins after the write: the writer keeps it (latched)
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["source"], 2) << "SOURCE_SNN";
  EXPECT_EQ(j["effective_step"], -1);
  EXPECT_EQ(j["requested_by"], "interop-test");
}

}  // namespace
}  // namespace spikeservo
