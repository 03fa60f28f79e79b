// Services on three "hosts": network namespaces joined by veth links to a bridge
// (deploy/netns.sh), a Fast DDS discovery server on the first, every participant its client
// over UDP. A short training and an evaluation run across them must see every step and end
// bit-identical to the same run on one host over shared memory.
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <signal.h>

#include <filesystem>
#include <map>
#include <sstream>
#include <optional>
#include <string>
#include <vector>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using testing::ServiceSet;
using testing::shell_quote;
namespace fs = std::filesystem;

const std::string kNetns = shell_quote((ServiceSet::source_dir() / "deploy" / "netns.sh").string());

// Three namespaces h1, h2, h3 (plus the bridge's), named after this test process and deleted
// on every path out of it. Sets left by test processes that were killed (a ctest timeout) are
// removed first: their pid no longer exists.
class NetnsHosts {
 public:
  NetnsHosts() : prefix_("ss" + std::to_string(getpid())) {
    const auto listed = testing::run_command("ip netns list | sed -n 's/^ss\\([0-9][0-9]*\\)-.*/\\1/p' | sort -u");
    std::istringstream pids(listed.out);
    for (long pid = 0; pids >> pid;) {
      if (pid == getpid() || kill(static_cast<pid_t>(pid), 0) != 0) {
        (void)testing::run_command("bash " + kNetns + " down ss" + std::to_string(pid));
      }
    }
    up_ = testing::run_command("bash " + kNetns + " up " + prefix_ + " h1 h2 h3", 30s);
  }
  ~NetnsHosts() { (void)testing::run_command("bash " + kNetns + " down " + prefix_, 30s); }
  NetnsHosts(const NetnsHosts&) = delete;
  NetnsHosts& operator=(const NetnsHosts&) = delete;

  [[nodiscard]] const testing::CommandResult& up_result() const { return up_; }
  [[nodiscard]] std::string ns(const std::string& host) const { return prefix_ + "-" + host; }
  [[nodiscard]] std::string on(const std::string& host) const { return "ip netns exec " + ns(host) + " "; }
  // physics and the discovery server on h1, camera and expert on h2, the SNN's services and the
  // operator on h3; every participant a discovery client over UDP.
  [[nodiscard]] std::map<std::string, std::string> placement() const {
    return {{"SPIKESERVO_DDS_PROFILE", "spikeservo_discovery_client"},
            {"SPIKESERVO_DISCOVERY_SERVER", "10.231.0.1:11811"},
            {"SPIKESERVO_PLACE_DISCOVERY", ns("h1")},
            {"SPIKESERVO_PLACE_PHYSICS", ns("h1")},
            {"SPIKESERVO_PLACE_CAMERA", ns("h2")},
            {"SPIKESERVO_PLACE_EXPERT", ns("h2")},
            {"SPIKESERVO_PLACE_SNN_INFERENCE", ns("h3")},
            {"SPIKESERVO_PLACE_CLI", ns("h3")}};
  }

 private:
  std::string prefix_;
  testing::CommandResult up_;
};

struct RunResult {
  std::vector<nlohmann::json> trained;  // train_log lines of trained episodes
  int dropped = 0;                      // attempts re-run because a sample came late
  std::vector<std::uint8_t> weights;    // final checkpoint, byte for byte
  nlohmann::json summary;               // the evaluation's summary.json
  std::map<std::string, std::string> runs;  // runs/*.csv by file name
  std::string logs;                     // for failure messages
  std::map<std::string, std::string> netns_of;  // service -> the namespace its process runs in
};

constexpr int kEpisodes = 6;
constexpr int kSteps = 60;

// Trains kEpisodes short episodes (DAgger 0.5, so snn_inference flies some), then evaluates the
// result from one pose; `hosts` null means everything on this host with the default profile.
RunResult train_and_evaluate(const NetnsHosts* hosts) {
  RunResult out;
  ServiceSet services({"physics", "camera", "expert", "snn_inference"},
                      {{"physics", "--set lockstep.await_features=true"}}, hosts ? hosts->placement() : std::map<std::string, std::string>{});
  if (!services.ok()) {
    ADD_FAILURE() << services.up_result().out << services.up_result().err << services.log("physics");
    return out;
  }
  for (const char* svc : {"discovery", "physics", "camera", "expert", "snn_inference"}) {
    if (services.pid(svc) <= 0) continue;
    const auto r = testing::run_command("ip netns identify " + std::to_string(services.pid(svc)));
    out.netns_of[svc] = r.out.empty() ? "" : r.out.substr(0, r.out.find('\n'));
  }
  const std::string on_h3 = hosts ? hosts->on("h3") : "";
  const fs::path train = services.run_dir() / "train", eval = services.run_dir() / "eval";
  const auto learner = testing::run_command(
      services.env_prefix() + " " + on_h3 + testing::bin_path("spikeservo_snn_learner") + " --episodes " +
          std::to_string(kEpisodes) + " --dagger 0.5 --set curriculum.start_steps=" + std::to_string(kSteps) +
          " --set curriculum.end_steps=" + std::to_string(kSteps) +
          " --set snn.training.optimiser.lr=0.003 --set connect_timeout_s=30 --run-dir " + shell_quote(train.string()),
      100s);  // twice 100 + 60 s stays inside the ctest TIMEOUT
  out.logs = learner.err;
  EXPECT_EQ(learner.exit_code, 0) << learner.out << learner.err;
  for (const auto& line : testing::read_jsonl(train / "train_log.jsonl")) {
    if (line["trained"].get<bool>()) {
      out.trained.push_back(line);
    } else {
      ++out.dropped;
    }
  }
  out.weights = testing::read_bytes(train / "checkpoints" / "latest.safetensors");
  const auto evaluate = testing::run_command(
      services.env_prefix() + " " + on_h3 + testing::bin_path("spikeservo") + " evaluate --weights " +
          shell_quote((train / "checkpoints" / "latest.safetensors").string()) + " --poses 1 --steps 80 --seed 9 --frames 0" +
          " --out " + shell_quote(eval.string()) + " --set connect_timeout_s=30 --set start_timeout_s=30 --set ack_timeout_s=30",
      60s);
  EXPECT_EQ(evaluate.exit_code, 0) << evaluate.out << evaluate.err;
  out.summary = nlohmann::json::parse(testing::BackgroundProcess::read_text(eval / "summary.json"), nullptr, false);
  for (const auto& e : fs::directory_iterator(eval / "runs")) {
    out.runs[e.path().filename().string()] = testing::BackgroundProcess::read_text(e.path());
  }
  return out;
}

TEST(MultiHostTest, TrainingAndEvaluationAcrossThreeHostsSeeEveryStepAndMatchTheSingleHostRunBitForBit) {
  if (geteuid() != 0) GTEST_SKIP() << "network namespaces need root (CI runs as root)";
  NetnsHosts hosts;
  ASSERT_EQ(hosts.up_result().exit_code, 0) << hosts.up_result().err;
  // Nothing but each other is reachable: one route (the hosts' own subnet), one link besides lo.
  for (int i = 1; i <= 3; ++i) {
    const std::string ns = hosts.ns("h" + std::to_string(i));
    EXPECT_EQ(testing::run_command("ip -n " + ns + " -4 route show").out,
              "10.231.0.0/24 dev eth0 proto kernel scope link src 10.231.0." + std::to_string(i) + " \n");
    EXPECT_EQ(testing::run_command("ip -n " + ns + " -o link show | awk -F'[:@]' '{print $2}' | tr -d ' '").out,
              "lo\neth0\n");
  }

  const RunResult spread = train_and_evaluate(&hosts);
  const RunResult local = train_and_evaluate(nullptr);
  const std::map<std::string, std::string> placed = {{"discovery", hosts.ns("h1")}, {"physics", hosts.ns("h1")},
                                                     {"camera", hosts.ns("h2")},    {"expert", hosts.ns("h2")},
                                                     {"snn_inference", hosts.ns("h3")}};
  EXPECT_EQ(spread.netns_of, placed) << "each service ran on its host";

  // Every step of every trained episode arrived, on both: no attempt had to be re-run.
  EXPECT_EQ(spread.dropped, 0) << spread.logs;
  EXPECT_EQ(local.dropped, 0) << local.logs;
  ASSERT_EQ(spread.trained.size(), static_cast<std::size_t>(kEpisodes)) << spread.logs;
  ASSERT_EQ(local.trained.size(), static_cast<std::size_t>(kEpisodes)) << local.logs;
  int snn_flown = 0;
  for (int i = 0; i < kEpisodes; ++i) {
    const auto& a = spread.trained[static_cast<std::size_t>(i)];
    const auto& b = local.trained[static_cast<std::size_t>(i)];
    EXPECT_EQ(a["steps_completed"], kSteps) << a.dump();
    EXPECT_EQ(a["missed_deadlines"], 0) << a.dump();
    EXPECT_EQ(a["index"], b["index"]);
    EXPECT_EQ(a["loss"], b["loss"]) << "episode " << i;
    EXPECT_EQ(a["final_error"], b["final_error"]) << "episode " << i;
    snn_flown += a["snn_steps"].get<int>() > 0;
  }
  EXPECT_GT(snn_flown, 0) << "snn_inference on h3 flew physics on h1 in some episodes";
  ASSERT_FALSE(spread.weights.empty());
  EXPECT_TRUE(spread.weights == local.weights) << "the trained weights differ";

  ASSERT_FALSE(spread.summary.is_discarded());
  ASSERT_EQ(spread.summary["runs"].size(), 2U);
  for (const auto& run : spread.summary["runs"]) {
    EXPECT_EQ(run["missing_samples"], 0) << run.dump();
    EXPECT_EQ(run["steps"], 80) << run.dump();
  }
  ASSERT_EQ(spread.runs.size(), 2U);
  EXPECT_EQ(spread.runs, local.runs) << "every flown step (state, commands, features, spikes) is identical";
}

}  // namespace
}  // namespace spikeservo
