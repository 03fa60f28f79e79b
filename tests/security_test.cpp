// The secure profile end to end: real physics and expert binaries with their own certificates
// and grants (deploy/security/make-certs.sh), operated by the CLI under the operator identity,
// while an intruder on the same host and DDS domain tries to fly the vehicle.
#include "spikeservo/dds/aligned_payload.hpp"
#include "spikeservo/dds/participant.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/testing/command_flood.hpp"
#include "spikeservo/testing/fuzz.hpp"
#include "spikeservo/testing/keystore.hpp"
#include "spikeservo/testing/service_set.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <spikeservo/msg/CommandPubSubTypes.h>

#include <chrono>
#include <future>
#include <stdexcept>
#include <string>
#include <thread>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using testing::ServiceSet;

nlohmann::json json_line(const testing::CommandResult& r) {
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "one JSON line: " << r.out << r.err;
  return nlohmann::json::parse(r.out);
}

// The intruder of these tests: a participant of the default (open) profile, without a
// certificate, running testing::CommandFlood. It picks its writer's QoS, as an attacker does: the
// services' Command QoS with Fast DDS's default heartbeat on every sample (once the history is
// full) put back, which repairs a flood's lost samples fastest. The services turn it off; a flood
// without it did not always get through to a loaded physics (docs/architecture.md), and the
// control below is about security, not about the flood's QoS.
class OpenIntruder {
 public:
  OpenIntruder(int domain, std::vector<std::uint32_t> episode_ids)
      : participant_(testing::participant_options(domain, "spikeservo/intruder")),
        writer_(participant_),
        flood_([this](const VelocityCommand& c) { writer_.write(c); }, std::move(episode_ids)) {}
  [[nodiscard]] long sent() const { return flood_.sent(); }

 private:
  class EagerCommandWriter {
   public:
    explicit EagerCommandWriter(dds::Participant& p) : p_(p) {
      namespace fdds = eprosima::fastdds::dds;
      fdds::DataWriterQos qos;
      const std::string profile = std::string(dds::topics::kCommand.spec.writer_role) + "_writer";
      if (p.publisher().get_datawriter_qos_from_profile(profile, qos) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        throw std::runtime_error("no DDS profile " + profile);
      }
      qos.reliable_writer_qos().disable_heartbeat_piggyback = false;
      auto& topic = p.topic(dds::topic_name(dds::topics::kCommand.spec),
                            fdds::TypeSupport(new dds::AlignedPayload<spikeservo::msg::CommandPubSubType>()));
      writer_ = p.publisher().create_datawriter(&topic, qos);
      if (writer_ == nullptr) throw std::runtime_error("the intruder cannot create its Command writer");
    }
    ~EagerCommandWriter() { p_.publisher().delete_datawriter(writer_); }
    EagerCommandWriter(const EagerCommandWriter&) = delete;
    EagerCommandWriter& operator=(const EagerCommandWriter&) = delete;
    void write(const VelocityCommand& c) {
      auto m = msgs::to_msg(c);
      writer_->write(&m);
    }

   private:
    dds::Participant& p_;
    eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  };

  dds::Participant participant_;  // plain profile: no certificate
  EagerCommandWriter writer_;
  testing::CommandFlood flood_;  // declared last: stopped before the writer goes
};

class SecureProfileTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(keystore_.ok()) << keystore_.result().err; }
  std::map<std::string, std::string> secure_env() const {
    return {{"SPIKESERVO_DDS_PROFILE", "spikeservo_secure"}, {"SPIKESERVO_SECURITY_DIR", keystore_.dir().string()}};
  }
  testing::Keystore keystore_;
};

TEST_F(SecureProfileTest, TheAuthorisedSystemFliesBitIdenticallyWhileAnUnauthenticatedFloodOfCommandsIsNeverApplied) {
  // The EXTERNAL episode below ends after 10 missed deadlines (3 s). 0.3 s is 600 times a secure
  // step on an idle machine (0.47 ms, docs/benchmarks.md), so the expert's episode under the flood
  // misses none even on a loaded one.
  ServiceSet services({"physics", "expert"},
                      {{"physics", "--set lockstep.command_deadline_s=0.3 --set lockstep.source_lost_after_missed_steps=10"}},
                      secure_env());
  ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err << services.log("physics");
  const auto reference = services.cli("episode --in-process --steps 300 --seed 5");
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  const auto ref = json_line(reference);

  OpenIntruder flood(services.domain(), {4243, 4244});
  const auto flown = services.cli("episode --steps 300 --seed 5 --episode-id 4243 --source expert");
  ASSERT_EQ(flown.exit_code, 0) << flown.out << flown.err << services.log("physics");
  const auto j = json_line(flown);
  EXPECT_GT(flood.sent(), 1000) << "the intruder was running during the episode";
  EXPECT_EQ(j["status"], "completed");
  EXPECT_EQ(j["rejected_commands"], 0) << "physics never even saw the intruder's samples";
  EXPECT_EQ(j["missed_deadlines"], 0);
  EXPECT_EQ(j["final_pos_m"], ref["final_pos_m"]) << "bit-identical to the in-process run (JSON keeps 17 digits)";

  // With the intruder as the only EXTERNAL source, physics gets no command at all.
  const auto external = services.cli("episode --steps 100 --seed 5 --episode-id 4244 --source external");
  EXPECT_NE(external.exit_code, 0);
  const auto e = json_line(external);
  EXPECT_EQ(e["status"], "source_lost") << external.out;
  EXPECT_THAT(e["reason"].get<std::string>(), HasSubstr("no command from external"));
}

// The control for the test above: the same intruder against the default (open) profile does fly
// the vehicle, so its failure under the secure profile is the security's doing.
TEST_F(SecureProfileTest, WithoutTheSecureProfileTheSameIntruderFliesTheVehicle) {
  // The flood is blind: physics drops commands for later steps, so each step waits for the flood's
  // next pass over all 601 steps (1,202 commands). A pass took 48 ms on average in a loaded CI run,
  // and one there took over 0.25 s (one missed deadline). 2 s is 40 passes; an answered step does
  // not wait for the deadline, so it costs nothing while the intruder keeps answering.
  ServiceSet services({"physics", "expert"}, {{"physics", "--set lockstep.command_deadline_s=2"}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  OpenIntruder flood(services.domain(), {4245});
  const auto external = services.cli("episode --steps 100 --seed 5 --episode-id 4245 --source external");
  const auto e = json_line(external);
  EXPECT_NE(e["status"], "source_lost") << external.out << external.err;
  EXPECT_EQ(e["missed_deadlines"], 0) << "the intruder answered every step";
  // It steers to -x, +y and down, as the flood commands: it crashes the vehicle into the floor.
  EXPECT_LT(e["final_pos_m"][0].get<double>(), e["initial_pos_m"][0].get<double>() - 0.3) << external.out;
  EXPECT_GT(e["final_pos_m"][1].get<double>(), e["initial_pos_m"][1].get<double>() + 0.3) << external.out;
  EXPECT_EQ(e["status"], "crashed") << external.out;
}

TEST_F(SecureProfileTest, AServiceWithoutAGrantForItsTopicsStopsWithAClearError) {
  // The expert started under the camera's identity may not publish Command.
  ServiceSet services({"physics"}, {}, secure_env());
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  const auto expert = (ServiceSet::build_dir() / "bin" / "spikeservo_expert").string();
  const auto r = testing::run_command("SPIKESERVO_DOMAIN=" + std::to_string(services.domain()) +
                                          " SPIKESERVO_DDS_PROFILE=spikeservo_secure SPIKESERVO_SECURITY_DIR=" +
                                          testing::shell_quote(keystore_.dir().string()) +
                                          " SPIKESERVO_SECURITY_IDENTITY=camera " + testing::shell_quote(expert),
                                      30s);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("rt/spikeservo/command"));
  EXPECT_THAT(r.err, HasSubstr("identity 'camera'"));
  // The operator may request episodes but not publish weights: by default only the learner may.
  const auto weights = services.run_dir() / "w.safetensors";
  ASSERT_EQ(testing::run_command(testing::shell_quote((ServiceSet::build_dir() / "bin" / "spikeservo-snn").string()) +
                                 " init --seed 1 --out " + testing::shell_quote(weights.string()))
                .exit_code,
            0);
  const auto w = services.cli("weights publish " + testing::shell_quote(weights.string()));
  EXPECT_NE(w.exit_code, 0);
  EXPECT_THAT(w.err, HasSubstr("identity 'cli'"));
  EXPECT_THAT(w.err, HasSubstr("rt/spikeservo/snn_weights"));
}

}  // namespace
}  // namespace spikeservo
