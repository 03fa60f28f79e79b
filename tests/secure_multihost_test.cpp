// The secure multi-host profile (spikeservo_secure_peers) on network-namespace hosts
// (deploy/netns.sh): services placed by deploy/up.sh --hosts with the shipped
// deploy/multihost/netns-3-hosts-secure.env (its namespaces renamed to this test's), every
// participant authenticated by its certificate, discovery by unicast to the listed hosts, no
// discovery server. A training and an evaluation across three hosts match the single-host run;
// participants on a fourth host without a valid certificate, or without a Command grant, get
// nowhere. Every TEST is its own ctest process with its own namespaces, domain and keystores.
#include "spikeservo/testing/keystore.hpp"
#include "spikeservo/testing/netns_hosts.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/temp_dir.hpp"
#include "spikeservo/testing/training_run.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using ::testing::StartsWith;
using testing::NetnsHosts;
using testing::ServiceSet;
using testing::shell_quote;
namespace fs = std::filesystem;

const fs::path kShippedHosts = ServiceSet::source_dir() / "deploy" / "multihost" / "netns-3-hosts-secure.env";

nlohmann::json json_line(const testing::CommandResult& r) {
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "one JSON line: " << r.out << r.err;
  return nlohmann::json::parse(r.out, nullptr, false);
}

// spikeservo_test_peer on a host (tests/tools/test_peer.cpp): a participant that reads State and
// tries to command. Stopped with SIGTERM by stop(), SIGKILLed on any other way out.
class Peer {
 public:
  Peer(const std::string& env, const std::string& on_host, const std::string& args, const fs::path& dir,
       const std::string& name)
      : report_(dir / (name + ".json")),
        process_("exec env " + env + " " + on_host + testing::bin_path("spikeservo_test_peer") + " --report " +
                     shell_quote(report_.string()) + " " + args,
                 dir / (name + ".out"), dir / (name + ".err")) {}

  // Its latest report (rewritten every 100 ms), or null before the first.
  [[nodiscard]] nlohmann::json report() const {
    auto j = nlohmann::json::parse(testing::BackgroundProcess::read_text(report_), nullptr, false);
    return j.is_discarded() ? nlohmann::json() : j;
  }
  // Waits until its State reader matched physics's writer (the participant joined).
  bool joined(std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto r = report();
      if (!r.is_null() && r["state_writers_matched"].get<int>() >= 1) return true;
      std::this_thread::sleep_for(100ms);
    }
    return false;
  }
  // SIGTERM, then its final report.
  nlohmann::json stop() {
    kill(process_.pid(), SIGTERM);
    // 20 s: deleting a participant takes well under a second, a few on a loaded machine.
    EXPECT_EQ(process_.wait(20s), 0) << process_.err();
    return report();
  }
  [[nodiscard]] std::string err() const { return process_.err(); }

 private:
  fs::path report_;
  testing::BackgroundProcess process_;
};

class SecureMultiHostTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root (CI runs as root)";
  }

  // The shipped hosts file with this test's namespaces, plus `extra` lines; the services' and the
  // CLI's environment is its variables and `keystore`.
  std::map<std::string, std::string> hosts_file(const NetnsHosts& hosts, const fs::path& keystore,
                                                const std::string& extra = "") {
    auto vars = testing::write_hosts_file(kShippedHosts, hosts, hosts_path(), extra);
    vars["SPIKESERVO_SECURITY_DIR"] = keystore.string();
    return vars;
  }
  [[nodiscard]] fs::path hosts_path() const { return dir_ / "hosts.env"; }
  [[nodiscard]] std::string up_options() const { return "--hosts " + shell_quote(hosts_path().string()); }

  testing::TempDir dir_{"spikeservo-secure-hosts"};
};

// A fourth host for the intruders, listed in SPIKESERVO_PEERS like the others: every service
// announces itself to it, so only the certificate keeps its participants out (a host that is not
// listed hears nobody's announcements, and would prove nothing).
std::string four_peers() {
  return "SPIKESERVO_PEERS=" + NetnsHosts::address(1) + "," + NetnsHosts::address(2) + "," + NetnsHosts::address(3) +
         "," + NetnsHosts::address(4) + "\n";
}

// The operator CLI on h3, as the hosts file places it. 30 s for each of its waits: discovery and
// authentication of a new participant take 1-3 s on this machine under load.
testing::CommandResult cli_on_h3(const ServiceSet& services, const NetnsHosts& hosts, const std::string& args) {
  return testing::run_command(services.env_prefix() + " " + hosts.on("h3") + testing::bin_path("spikeservo") + " " +
                                  args + " --set connect_timeout_s=30 --set ack_timeout_s=30 --set start_timeout_s=30",
                              120s);
}

TEST_F(SecureMultiHostTest, TrainingAndEvaluationAcrossThreeHostsMatchTheSingleHostRunBitForBit) {
  NetnsHosts hosts(3);
  ASSERT_EQ(hosts.up_result().exit_code, 0) << hosts.up_result().err;
  EXPECT_EQ(hosts.isolation_problems(), "");
  const testing::Keystore keystore("--learner-requests-episodes --operator-publishes-weights");
  ASSERT_TRUE(keystore.ok()) << keystore.result().err;
  // h3's own keystore, as it would be copied to that machine: no CA key, no other host's keys.
  const fs::path h3_keys = dir_ / "h3-keystore";
  const auto bundle = testing::run_command(
      "bash " + shell_quote((ServiceSet::source_dir() / "deploy" / "security" / "host-keystore.sh").string()) +
      " --from " + shell_quote(keystore.dir().string()) + " --out " + shell_quote(h3_keys.string()) +
      " snn_learner cli");
  ASSERT_EQ(bundle.exit_code, 0) << bundle.err;
  EXPECT_FALSE(fs::exists(h3_keys / "ca.key.pem"));
  EXPECT_FALSE(fs::exists(h3_keys / "physics.key.pem"));

  testing::TrainingRun spread;
  {
    ServiceSet services(testing::training_services(), testing::training_args(), hosts_file(hosts, keystore.dir()),
                        up_options());
    ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err << services.log("physics");
    std::map<std::string, std::string> netns_of;
    for (const char* svc : {"physics", "camera", "expert", "snn_inference"}) {
      netns_of[svc] = testing::netns_of(services.pid(svc));
    }
    EXPECT_EQ(netns_of, (std::map<std::string, std::string>{{"physics", hosts.ns("h1")},
                                                            {"camera", hosts.ns("h2")},
                                                            {"expert", hosts.ns("h2")},
                                                            {"snn_inference", hosts.ns("h3")}}))
        << "each service ran on its host";
    EXPECT_LE(services.pid("discovery"), 0) << "no discovery server";
    // Nothing multicast: no host joined a multicast group beyond the all-hosts one every interface
    // has (/proc/net/igmp lists groups as little-endian hex: 239.255.0.1 is 0100FFEF), and no
    // socket listens on the domain's multicast ports (7400 + 250 d, + 1).
    const int base = 7400 + 250 * services.domain();
    for (const char* h : {"h1", "h2", "h3"}) {
      const auto groups =
          testing::run_command(hosts.on(h) + "awk '/^\\t/ && $1 != \"010000E0\" {print $1}' /proc/net/igmp");
      EXPECT_EQ(groups.out, "") << h << " joined multicast groups";
      const auto ports = testing::run_command(hosts.on(h) + "ss -Huln '( sport = :" + std::to_string(base) +
                                              " or sport = :" + std::to_string(base + 1) + " )'");
      EXPECT_EQ(ports.out, "") << h;
    }
    // The learner and the evaluation run from h3's own keystore (snn_learner, cli).
    spread = testing::train_and_evaluate(services, hosts.on("h3"), "SPIKESERVO_SECURITY_DIR=" + h3_keys.string());
  }
  ServiceSet local_services(testing::training_services(), testing::training_args());
  ASSERT_TRUE(local_services.ok()) << local_services.up_result().err;
  testing::expect_identical_runs(spread, testing::train_and_evaluate(local_services));
}

TEST_F(SecureMultiHostTest, AParticipantWithoutAValidCertificateOnAFourthHostSeesNoStateAndItsCommandsAreNeverApplied) {
  NetnsHosts hosts(4);
  ASSERT_EQ(hosts.up_result().exit_code, 0) << hosts.up_result().err;
  const testing::Keystore keystore, foreign;  // foreign: complete and self-consistent, another CA
  ASSERT_TRUE(keystore.ok() && foreign.ok()) << keystore.result().err << foreign.result().err;
  // After 3 missed deadlines (1 s each) an episode ends source_lost: the EXTERNAL one below.
  ServiceSet services({"physics", "expert"}, {{"physics", "--set lockstep.source_lost_after_missed_steps=3"}},
                      hosts_file(hosts, keystore.dir(), four_peers()), up_options());
  ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err << services.log("physics");
  const auto reference = json_line(services.cli("episode --in-process --steps 300 --seed 5"));

  // On h4: an intruder without any certificate, one with a certificate from another CA (as the
  // expert, whose grant there allows Command), both flooding the episodes below; and a control
  // with our CA's camera certificate, which shows that h4 does reach the services.
  const std::string env = services.env_prefix(), on_h4 = hosts.on("h4"), flood = " --flood 4243,4244";
  const std::string common = " --domain " + std::to_string(services.domain());
  Peer open(env, on_h4,
            common + " --profile test_open_peers --profiles-file " +
                shell_quote((ServiceSet::source_dir() / "tests" / "support" / "dds" / "open_peers_profiles.xml").string()) +
                flood,
            dir_.path(), "open");
  Peer forged(env, on_h4,
              common + " --profile spikeservo_secure_peers --identity expert --keystore " +
                  shell_quote(foreign.dir().string()) + flood,
              dir_.path(), "foreign_ca");
  Peer control(env, on_h4,
               common + " --profile spikeservo_secure_peers --identity camera --keystore " +
                   shell_quote(keystore.dir().string()),
               dir_.path(), "control");
  // 30 s: authenticating a new participant takes 1-3 s here under load. The intruders started at
  // the same moment, so they have had at least as long to join as the control needed.
  ASSERT_TRUE(control.joined(30s)) << control.err();

  // The operator hands the vehicle to the expert (a SourceSelect: its payload is not a multiple
  // of 4 bytes long, which only spikeservo/dds/aligned_payload.hpp gets through the signing).
  const auto select = cli_on_h3(services, hosts, "select expert");
  EXPECT_EQ(select.exit_code, 0) << select.out << select.err;
  const auto flown = cli_on_h3(services, hosts, "episode --steps 300 --seed 5 --episode-id 4243 --source expert");
  ASSERT_EQ(flown.exit_code, 0) << flown.out << flown.err << services.log("physics");
  const auto f = json_line(flown);
  EXPECT_EQ(f["status"], "completed");
  EXPECT_EQ(f["missed_deadlines"], 0);
  EXPECT_EQ(f["rejected_commands"], 0) << "physics never even saw the intruders' samples";
  EXPECT_EQ(f["final_pos_m"], reference["final_pos_m"]) << "bit-identical to the in-process run (JSON keeps 17 digits)";
  // With the intruders as the only EXTERNAL sources, physics gets no command at all.
  const auto e = json_line(cli_on_h3(services, hosts, "episode --steps 100 --seed 5 --episode-id 4244 --source external"));
  EXPECT_EQ(e["status"], "source_lost") << e.dump();
  EXPECT_THAT(e["reason"].get<std::string>(), HasSubstr("no command from external"));

  const auto control_report = control.stop();
  EXPECT_GT(control_report["states_received"].get<long>(), 0) << control_report.dump() << control.err();
  for (Peer* intruder : {&open, &forged}) {
    const auto r = intruder->stop();
    ASSERT_FALSE(r.is_null()) << intruder->err();
    EXPECT_EQ(r["participant"], "created") << r.dump();
    EXPECT_EQ(r["command_writer"], "created") << "its own library lets it write: " << r.dump();
    EXPECT_GT(r["commands_sent"].get<long>(), 1000) << "it flooded during both episodes: " << r.dump();
    EXPECT_EQ(r["states_received"], 0) << r.dump();
    EXPECT_EQ(r["state_writers_matched"], 0) << r.dump();
    EXPECT_EQ(r["command_readers_matched"], 0) << r.dump();
  }
}

TEST_F(SecureMultiHostTest, ACertifiedParticipantWithoutACommandGrantIsRefusedThoughItJoinsAndSeesState) {
  NetnsHosts hosts(4);
  ASSERT_EQ(hosts.up_result().exit_code, 0) << hosts.up_result().err;
  const testing::Keystore keystore("--identity intruder");  // a certificate with no grant at all
  ASSERT_TRUE(keystore.ok()) << keystore.result().err;
  ServiceSet services({"physics", "expert"}, {}, hosts_file(hosts, keystore.dir(), four_peers()), up_options());
  ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err << services.log("physics");
  const std::string env = services.env_prefix(), on_h4 = hosts.on("h4");
  const std::string secure = " --domain " + std::to_string(services.domain()) + " --profile spikeservo_secure_peers";

  // The camera's certificate: it authenticates and may read State, but not publish Command.
  Peer camera(env, on_h4, secure + " --identity camera", dir_.path(), "camera");
  ASSERT_TRUE(camera.joined(30s)) << camera.err();  // 30 s: as in the test above
  const auto flown = cli_on_h3(services, hosts, "episode --steps 100 --seed 5 --source expert");
  EXPECT_EQ(flown.exit_code, 0) << flown.out << flown.err;
  const auto r = camera.stop();
  EXPECT_THAT(r["command_writer"].get<std::string>(), StartsWith("refused"));
  EXPECT_THAT(r["command_writer"].get<std::string>(), HasSubstr("rt/spikeservo/command"));
  EXPECT_THAT(r["command_writer"].get<std::string>(), HasSubstr("identity 'camera'"));
  EXPECT_GT(r["states_received"].get<long>(), 0) << "it did join: " << r.dump();

  // The expert's binary started there under the camera's identity stops with a clear error.
  const auto expert = testing::run_command(env + " SPIKESERVO_SECURITY_IDENTITY=camera " + on_h4 +
                                               testing::bin_path("spikeservo_expert"),
                                           60s);
  EXPECT_NE(expert.exit_code, 0);
  EXPECT_THAT(expert.err, HasSubstr("rt/spikeservo/command"));
  EXPECT_THAT(expert.err, HasSubstr("identity 'camera'"));

  // A certificate of our CA without any grant cannot even join the domain.
  const fs::path report = dir_ / "no_grant.json";
  const auto no_grant = testing::run_command("env " + env + " " + on_h4 + testing::bin_path("spikeservo_test_peer") +
                                                 secure + " --identity intruder --report " + shell_quote(report.string()),
                                             60s);
  EXPECT_EQ(no_grant.exit_code, 3) << no_grant.err;
  const auto n = nlohmann::json::parse(testing::BackgroundProcess::read_text(report), nullptr, false);
  ASSERT_FALSE(n.is_discarded()) << no_grant.err;
  EXPECT_THAT(n["participant"].get<std::string>(), StartsWith("refused")) << n.dump();
}

// No root needed: up.sh refuses before it starts anything.
TEST(SecureHostsFileTest, AHostsFileWithoutPeersOrWithoutAKeystoreIsRefusedNamingWhatIsMissing) {
  const testing::TempDir dir("spikeservo-secure-hosts");
  std::ifstream in(kShippedHosts);
  std::string shipped((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string no_peers;
  std::istringstream lines(shipped);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("SPIKESERVO_PEERS=", 0) != 0) no_peers += line + "\n";
  }
  std::ofstream(dir / "no-peers.env") << no_peers;
  const testing::Keystore keystore;
  ASSERT_TRUE(keystore.ok()) << keystore.result().err;
  {
    ServiceSet services({"physics"}, {}, {{"SPIKESERVO_SECURITY_DIR", keystore.dir().string()}},
                        "--hosts " + shell_quote((dir / "no-peers.env").string()));
    EXPECT_FALSE(services.ok());
    EXPECT_THAT(services.up_result().err, HasSubstr("SPIKESERVO_PEERS is not set"));
    EXPECT_THAT(services.up_result().err, HasSubstr("no-peers.env"));
    EXPECT_EQ(services.pid("physics"), -1) << "nothing started";
  }
  ServiceSet services({"physics"}, {}, {{"SPIKESERVO_SECURITY_DIR", (dir / "missing").string()}},
                      "--hosts " + shell_quote(kShippedHosts.string()));
  EXPECT_FALSE(services.ok());
  EXPECT_THAT(services.up_result().err, HasSubstr("no keystore at " + (dir / "missing").string()));
  EXPECT_EQ(services.pid("physics"), -1) << "nothing started";
}

}  // namespace
}  // namespace spikeservo
