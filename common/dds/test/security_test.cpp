// DDS-Security with keystores made by deploy/security/make-certs.sh: who may join, who may
// publish, and that the checks happen on both sides (local creation and remote matching).
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/security.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/testing/domain_lease.hpp"
#include "spikeservo/testing/keystore.hpp"
#include "spikeservo/testing/temp_dir.hpp"

#include <gtest/gtest.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>

namespace spikeservo::dds {
namespace {

using namespace std::chrono_literals;
namespace wire = spikeservo::msg;
namespace fs = std::filesystem;

class SecurityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // These tests choose every keystore and identity themselves; a developer's exported
    // variables (docs/security.md's quick start) must not stand in for a missing one.
    unsetenv("SPIKESERVO_SECURITY_DIR");
    unsetenv("SPIKESERVO_SECURITY_IDENTITY");
    keystore_ = new testing::Keystore("--identity intruder");
    foreign_ = new testing::Keystore();
  }
  static void TearDownTestSuite() {
    delete keystore_;
    delete foreign_;
  }
  void SetUp() override {
    ASSERT_TRUE(keystore_->ok()) << keystore_->result().err;
    ASSERT_TRUE(foreign_->ok()) << foreign_->result().err;
  }

  ParticipantOptions secure(const std::string& identity, const fs::path& dir = keystore_->dir()) const {
    ParticipantOptions o;
    o.domain_id = lease_.id();
    o.profile = "spikeservo_secure";
    o.name = "spikeservo/" + identity;
    o.identity = identity;
    o.security_dir = dir;
    return o;
  }
  ParticipantOptions plain() const {
    ParticipantOptions o;
    o.domain_id = lease_.id();
    o.name = "spikeservo/plain";
    return o;
  }

  // Writes numbered commands until `reader` gets one or the timeout passes; the step it got.
  static std::optional<std::uint32_t> deliver(Writer<wire::CommandPubSubType>& writer,
                                              Reader<wire::CommandPubSubType>& reader,
                                              std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (std::uint32_t k = 0; std::chrono::steady_clock::now() < deadline; ++k) {
      wire::Command c;
      c.step(k);
      writer.write(c);
      std::this_thread::sleep_for(20ms);
      if (reader.take(c)) return c.step();
    }
    return std::nullopt;
  }

  static inline testing::Keystore* keystore_ = nullptr;
  static inline testing::Keystore* foreign_ = nullptr;
  testing::DomainLease lease_;
};

TEST_F(SecurityTest, AMissingKeystoreFileIsNamedInTheError) {
  try {
    (void)security_file_properties(keystore_->dir(), "nobody");
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("nobody.cert.pem"), std::string::npos) << e.what();
  }
  const auto props = security_file_properties(keystore_->dir(), "physics");
  ASSERT_EQ(props.size(), 6U);
  for (const auto& [name, value] : props) {
    EXPECT_EQ(value.rfind("file://", 0), 0U) << name;
    EXPECT_TRUE(fs::is_regular_file(value.substr(7))) << value;
  }
}

TEST_F(SecurityTest, ASecureProfileWithoutAKeystoreFailsBeforeTouchingTheNetwork) {
  ParticipantOptions o = secure("physics", "");
  EXPECT_THROW({ Participant p(o); }, std::invalid_argument);
}

TEST_F(SecurityTest, AuthorisedParticipantsExchangeEncryptedCommands) {
  Participant physics(secure("physics")), expert(secure("expert"));
  EXPECT_EQ(expert.security_identity(), "expert");
  Writer<wire::CommandPubSubType> writer(expert, topics::kCommand);
  Reader<wire::CommandPubSubType> reader(physics, topics::kCommand, {}, qos::kStream);
  ASSERT_TRUE(writer.wait_for_matched(1, 10s)) << "authentication and key exchange did not complete";
  EXPECT_TRUE(deliver(writer, reader, 5s).has_value());
}

TEST_F(SecurityTest, AParticipantWithoutACertificateNeverMatchesAndItsCommandsNeverArrive) {
  Participant physics(secure("physics")), expert(secure("expert")), intruder(plain());
  Reader<wire::CommandPubSubType> reader(physics, topics::kCommand, {}, qos::kStream);
  Writer<wire::CommandPubSubType> rogue(intruder, topics::kCommand);
  // The authorised writer proves the reader works, so the intruder's silence is not a slow start.
  Writer<wire::CommandPubSubType> writer(expert, topics::kCommand);
  ASSERT_TRUE(writer.wait_for_matched(1, 10s));
  EXPECT_FALSE(deliver(rogue, reader, 2s).has_value()) << "an unauthenticated command reached physics";
  EXPECT_EQ(rogue.matched_count(), 0);
  EXPECT_EQ(reader.matched_count(), 1) << "only the expert";
}

TEST_F(SecurityTest, SamplesOfEveryPayloadLengthArriveUnderPayloadProtection) {
  // SourceSelect ends in a string: requested_by of 0 to 7 characters gives payloads of every
  // length modulo 4. Unpadded, Fast DDS 2.9.1 decoded only those of a multiple of 4
  // (spikeservo/dds/aligned_payload.hpp).
  Participant physics(secure("physics")), cli(secure("cli"));
  Reader<wire::SourceSelectPubSubType> reader(physics, topics::kSourceSelect, {}, qos::kLatched);
  Writer<wire::SourceSelectPubSubType> writer(cli, topics::kSourceSelect);
  ASSERT_TRUE(writer.wait_for_matched(1, 10s) && reader.wait_for_matched(1, 10s));
  for (std::string note; note.size() < 8; note += 'x') {
    wire::SourceSelect sel;
    sel.requested_by(note);
    sel.episode_id(static_cast<std::uint32_t>(note.size()));
    ASSERT_TRUE(writer.write(sel));
    // 10 s: acknowledged within the writer's 50 ms heartbeat when it arrives at all.
    ASSERT_TRUE(writer.wait_for_acknowledgments(10s)) << note.size() << " characters never arrived";
    wire::SourceSelect got;
    ASSERT_TRUE(reader.take(got));
    EXPECT_EQ(got.requested_by().to_string(), note);
    EXPECT_EQ(got.episode_id(), note.size());
  }
}

TEST_F(SecurityTest, AnAuthenticatedIdentityWithoutAGrantToPublishCommandsIsRefused) {
  Participant camera(secure("camera"));
  try {
    Writer<wire::CommandPubSubType> w(camera, topics::kCommand);
    FAIL() << "the camera may not publish commands";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("identity 'camera'"), std::string::npos) << e.what();
  }
  // Nor weights (only the learner), even though it may read them.
  EXPECT_THROW((Writer<wire::SnnWeightsPubSubType>(camera, topics::kSnnWeights)),
               std::runtime_error);
  EXPECT_NO_THROW((Reader<wire::SnnWeightsPubSubType>(camera, topics::kSnnWeights, {}, qos::kWeights)));
  Participant learner(secure("snn_learner"));
  EXPECT_NO_THROW((Writer<wire::SnnWeightsPubSubType>(learner, topics::kSnnWeights)));
}

TEST_F(SecurityTest, ACertificateWithoutAnyGrantCannotJoinTheDomain) {
  EXPECT_THROW({ Participant p(secure("intruder")); }, std::runtime_error);
}

TEST_F(SecurityTest, ACertificateFromAnotherCaIsNotAuthenticated) {
  // The foreign keystore is complete and self-consistent: only its CA is not ours.
  Participant physics(secure("physics")), rogue_expert(secure("expert", foreign_->dir()));
  Reader<wire::CommandPubSubType> reader(physics, topics::kCommand, {}, qos::kStream);
  Writer<wire::CommandPubSubType> rogue(rogue_expert, topics::kCommand);
  EXPECT_FALSE(deliver(rogue, reader, 3s).has_value()) << "a command signed by a foreign CA reached physics";
  EXPECT_EQ(reader.matched_count(), 0);
  // The same reader does take commands from our own expert: the rogue's silence is the CA's doing.
  Participant expert(secure("expert"));
  Writer<wire::CommandPubSubType> writer(expert, topics::kCommand);
  EXPECT_TRUE(deliver(writer, reader, 10s).has_value());
  EXPECT_EQ(reader.matched_count(), 1);
}

TEST_F(SecurityTest, EditedPermissionsFailTheSignatureCheck) {
  // Copy the keystore and grant the camera Command by editing the signed document's text.
  const testing::TempDir copy("spikeservo-keystore-edit");
  const fs::path& dir = copy.path();
  fs::copy(keystore_->dir(), dir, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  std::ifstream in(dir / "permissions.p7s");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const std::string from = "<topic>rt/spikeservo/features</topic>";
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, from.size(), "<topic>rt/spikeservo/command</topic>");
  std::ofstream(dir / "permissions.p7s") << text;
  EXPECT_THROW({ Participant p(secure("camera", dir)); }, std::runtime_error);
}

}  // namespace
}  // namespace spikeservo::dds
