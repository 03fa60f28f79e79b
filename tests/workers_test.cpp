// Worker sets: N vehicle simulations (physics, camera, expert, snn_inference in namespaces
// w1..wN, started by deploy/up.sh --workers N) feeding one learner. The rule under test: the
// result depends on (seed, N), never on timing, on how many workers fly, or on a worker dying.

#include "spikeservo/testing/domain_lease.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using testing::ServiceSet;
using testing::shell_quote;

const std::vector<std::string> kWorkerServices{"physics", "camera", "expert", "snn_inference"};
const std::map<std::string, std::string> kArgs{{"physics", "--set lockstep.await_features=true"}};
constexpr std::uint32_t kEpisodes = 12, kSteps = 40;

struct Training {
  int exit_code = -1;
  std::string err;
  std::vector<nlohmann::json> log;
  std::vector<std::uint8_t> weights;
};

// The options snn_learner and `spikeservo train --in-process` share.
std::string training_args(const std::filesystem::path& dir, std::uint32_t workers) {
  return " --workers " + std::to_string(workers) + " --episodes " + std::to_string(kEpisodes) +
         " --dagger 0.5 --set curriculum.start_steps=" + std::to_string(kSteps) +
         " --set curriculum.end_steps=" + std::to_string(kSteps) + " --set snn.training.optimiser.lr=0.003 --run-dir " +
         shell_quote(dir.string());
}

std::string learner_command(const ServiceSet& set, const std::filesystem::path& dir, std::uint32_t workers,
                            const std::string& extra = "") {
  return set.env_prefix() + " " + testing::bin_path("spikeservo_snn_learner") + training_args(dir, workers) + " " + extra;
}

Training collect(const testing::CommandResult& r, const std::filesystem::path& dir) {
  Training t;
  t.exit_code = r.exit_code;
  t.err = r.err;
  t.log = testing::read_jsonl(dir / "train_log.jsonl");
  t.weights = testing::read_bytes(dir / "checkpoints" / "latest.safetensors");
  return t;
}

Training train(const ServiceSet& set, const std::filesystem::path& dir, std::uint32_t workers, const std::string& extra = "") {
  return collect(testing::run_command(learner_command(set, dir, workers, extra), 100s), dir);
}

std::vector<nlohmann::json> trained(const Training& t) {
  std::vector<nlohmann::json> out;
  for (const auto& l : t.log) {
    if (l["trained"].get<bool>()) out.push_back(l);
  }
  return out;
}

// Same episodes, same pinned versions, same losses, same weights byte for byte.
void expect_same_training(const Training& a, const Training& b) {
  const auto ta = trained(a), tb = trained(b);
  ASSERT_EQ(ta.size(), kEpisodes) << a.err;
  ASSERT_EQ(tb.size(), kEpisodes) << b.err;
  for (std::size_t i = 0; i < ta.size(); ++i) {
    EXPECT_EQ(ta[i]["index"], i);
    EXPECT_EQ(tb[i]["index"], i);
    EXPECT_EQ(ta[i]["seed"], tb[i]["seed"]) << i;
    EXPECT_EQ(ta[i]["weights_version"], tb[i]["weights_version"]) << i;
    EXPECT_EQ(ta[i]["loss"], tb[i]["loss"]) << i;
    EXPECT_EQ(ta[i]["final_error"], tb[i]["final_error"]) << i;
  }
  ASSERT_FALSE(a.weights.empty());
  EXPECT_TRUE(a.weights == b.weights) << "the trained weights differ";
}

// The same training with the learner's core and N closed loops in one process, no DDS.
Training train_in_process(const std::filesystem::path& dir, std::uint32_t workers) {
  return collect(testing::run_command(testing::bin_path("spikeservo") + " train --in-process" + training_args(dir, workers), 100s),
                 dir);
}

pid_t worker_pid(const ServiceSet& set, const std::string& worker, const std::string& service) {
  std::ifstream f(set.run_dir() / worker / (service + ".pid"));
  pid_t p = -1;
  f >> p;
  return p;
}

// One run of two workers is the reference; the same training with one of the two sets gone from
// the start, and with one SIGKILLed mid-training, must equal it. A CLI episode in the default
// namespace meanwhile reaches no worker.
TEST(WorkersTest, TwoWorkersTrainTheSameWeightsWithBothFlyingWithOneAndWithOneKilledMidway) {
  ServiceSet set(kWorkerServices, kArgs, {}, "--workers 2");
  ASSERT_TRUE(set.ok()) << set.up_result().out << set.up_result().err;
  for (const char* w : {"w1", "w2"}) ASSERT_TRUE(testing::alive(worker_pid(set, w, "physics"))) << w;
  // One `status` hears whoever it discovered in its listening window: on a loaded machine that can
  // be part of the set, so ask again (a minute at most) until both workers are seen whole.
  const auto both_up = [](const std::string& out) {
    return out.find("worker w1: idle episode 0 step 0; physics, camera, expert, snn_inference up\n") != std::string::npos &&
           out.find("worker w2: idle episode 0 step 0; physics, camera, expert, snn_inference up\n") != std::string::npos;
  };
  auto status = set.cli("status");
  for (const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
       !both_up(status.out) && std::chrono::steady_clock::now() < until;) {
    status = set.cli("status");
  }
  for (const char* w : {"w1", "w2"}) {
    EXPECT_THAT(status.out, HasSubstr(std::string("worker ") + w + ": idle episode 0 step 0; physics, camera, expert, "
                                      "snn_inference up\n"))
        << status.out << status.err;
  }

  auto cli = std::async(std::launch::async, [&] { return set.cli("episode --steps 20 --seed 3 --set connect_timeout_s=3"); });
  const Training both = train(set, set.run_dir() / "both", 2, "--set connect_timeout_s=30");
  const auto stray = cli.get();
  ASSERT_EQ(both.exit_code, 0) << both.err;
  EXPECT_EQ(stray.exit_code, 3) << "no physics in the default namespace: " << stray.out << stray.err;
  std::set<std::string> flew;
  for (const auto& l : trained(both)) flew.insert(l.value("worker", std::string()));
  EXPECT_EQ(flew, (std::set<std::string>{"w1", "w2"})) << "both workers flew";
  // The nodes add nothing but transport: two closed loops in one process train the same weights.
  const Training in_process = train_in_process(set.run_dir() / "in-process", 2);
  ASSERT_EQ(in_process.exit_code, 0) << in_process.err;
  expect_same_training(in_process, both);

  // w2's physics dies mid-training: its episode runs again on w1, nothing is lost or trained twice.
  testing::BackgroundProcess learner(learner_command(set, set.run_dir() / "killed", 2, "--set connect_timeout_s=30"),
                                     set.run_dir() / "killed.out", set.run_dir() / "killed.err");
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (learner.running() && std::chrono::steady_clock::now() < deadline &&
         testing::read_jsonl(set.run_dir() / "killed" / "train_log.jsonl").size() < 4) {
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_TRUE(learner.running()) << learner.err();
  ASSERT_TRUE(testing::sigkill(worker_pid(set, "w2", "physics")));
  ASSERT_EQ(learner.wait(90s), 0) << learner.err();
  Training killed = collect({0, learner.out(), learner.err()}, set.run_dir() / "killed");
  std::set<std::uint32_t> indexes;
  for (const auto& l : trained(killed)) EXPECT_TRUE(indexes.insert(l["index"].get<std::uint32_t>()).second) << "twice: " << l.dump();
  EXPECT_EQ(indexes.size(), kEpisodes);
  expect_same_training(killed, both);
  EXPECT_THAT(killed.err, HasSubstr("worker w2"));

  // w2 gone from the start: the learner starts with w1 after its connect timeout and says so.
  const auto down = testing::run_command(set.env_prefix() + " bash " +
                                             shell_quote((ServiceSet::source_dir() / "deploy" / "down.sh").string()) +
                                             " --run-dir " + shell_quote((set.run_dir() / "w2").string()),
                                         30s);
  ASSERT_EQ(down.exit_code, 0) << down.err;
  // 20 s: w1 must be found and settled within it on a loaded machine; w2 never comes.
  const Training one = train(set, set.run_dir() / "one", 2, "--set connect_timeout_s=20");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  EXPECT_THAT(one.err, HasSubstr("training with 1 of 2 workers"));
  expect_same_training(one, both);
}

// N = 1 in a namespace is the set of before, moved: bit-identical to the run without one.
TEST(WorkersTest, OneWorkerInANamespaceTrainsExactlyAsTheSetWithoutANamespace) {
  Training plain, named;
  {
    ServiceSet set(kWorkerServices, kArgs);
    ASSERT_TRUE(set.ok()) << set.up_result().err;
    plain = train(set, set.run_dir() / "t", 1, "--set connect_timeout_s=30");
    ASSERT_EQ(plain.exit_code, 0) << plain.err;
  }
  {
    ServiceSet set(kWorkerServices, kArgs, {{"SPIKESERVO_NAMESPACE", "w1"}});
    ASSERT_TRUE(set.ok()) << set.up_result().out << set.up_result().err;
    named = train(set, set.run_dir() / "t", 1, "--set connect_timeout_s=30");
    ASSERT_EQ(named.exit_code, 0) << named.err;
  }
  expect_same_training(named, plain);
  const testing::TempDir dir("spikeservo-workers");
  const Training in_process = train_in_process(dir / "t", 1);
  ASSERT_EQ(in_process.exit_code, 0) << in_process.err;
  expect_same_training(in_process, plain);
  for (const auto& l : trained(in_process)) EXPECT_FALSE(l.contains("worker")) << "one worker has no namespace";
  for (const auto& l : trained(named)) EXPECT_EQ(l.value("worker", std::string()), "w1");
  for (const auto& l : trained(plain)) EXPECT_FALSE(l.contains("worker")) << "the log of before, unchanged";
}

// The weights are fixed, so nothing an evaluation records may depend on how many workers fly it,
// or on whether they are processes or threads.
TEST(WorkersTest, AnEvaluationOverThreeWorkersRecordsExactlyTheRunsOfOneWorker) {
  const testing::TempDir dir("spikeservo-workers");
  const auto weights = dir / "w.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 4 --out " + shell_quote(weights.string()))
                .exit_code,
            0);
  const std::string eval = " --weights " + shell_quote(weights.string()) + " --poses 3 --steps 60 --seed 5 --frames 0";
  ServiceSet set(kWorkerServices, kArgs, {}, "--workers 3");
  ASSERT_TRUE(set.ok()) << set.up_result().out << set.up_result().err;
  const auto over_dds = set.cli("evaluate --workers 3 --out " + shell_quote((dir / "dds").string()) + eval, 120s);
  ASSERT_EQ(over_dds.exit_code, 0) << over_dds.out << over_dds.err;
  for (const char* n : {"1", "3"}) {
    const auto out = dir / (std::string("in-process-") + n);
    const auto local = testing::run_command(testing::bin_path("spikeservo") + " evaluate --in-process --workers " + n +
                                                " --out " + shell_quote(out.string()) + eval,
                                            120s);
    ASSERT_EQ(local.exit_code, 0) << local.err;
    for (std::uint32_t pose = 0; pose < 3; ++pose) {
      for (const char* c : {"expert", "snn"}) {
        const auto name = "runs/pose00" + std::to_string(pose) + "_" + c + ".csv";
        const auto a = testing::read_bytes(dir / "dds" / name);
        ASSERT_FALSE(a.empty()) << name;
        EXPECT_TRUE(a == testing::read_bytes(out / name)) << name << " differs from " << n << " worker(s) in process";
      }
    }
  }
  // A usage error names the option.
  const auto bad = testing::run_command(testing::bin_path("spikeservo") + " evaluate --workers 0" + eval, 30s);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.err + bad.out, HasSubstr("--workers"));
}

TEST(WorkersTest, ALearnerThatFindsNoWorkerStopsNamingTheNamespacesItLookedIn) {
  testing::DomainLease lease;
  const testing::TempDir dir("spikeservo-workers");
  const auto r = testing::run_command("SPIKESERVO_DOMAIN=" + std::to_string(lease.id()) + " " +
                                          testing::bin_path("spikeservo_snn_learner") + " --workers 3 --episodes 2 " +
                                          "--set connect_timeout_s=1 --run-dir " + shell_quote((dir / "t").string()),
                                      30s);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr("no worker found"));
  for (const char* w : {"w1", "w2", "w3"}) EXPECT_THAT(r.err, HasSubstr(std::string(w) + ": no physics")) << w;
  const auto bad = testing::run_command(testing::bin_path("spikeservo_snn_learner") + " --workers 9 --run-dir " +
                                            shell_quote((dir / "u").string()),
                                        30s);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.err + bad.out, HasSubstr("--workers"));
  const auto up = testing::run_command("bash " + shell_quote((ServiceSet::source_dir() / "deploy" / "up.sh").string()) +
                                           " --workers x --run-dir " + shell_quote((dir / "v").string()),
                                       30s);
  EXPECT_NE(up.exit_code, 0);
  EXPECT_THAT(up.err, HasSubstr("--workers takes a count from 1 to 8, not 'x'"));
}

}  // namespace
}  // namespace spikeservo
