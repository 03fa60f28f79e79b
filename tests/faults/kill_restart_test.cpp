// Fault suite, SIGKILL: each service in turn is killed mid-episode during a short DAgger training
// (physics waiting for the camera, as in deploy/train.sh), restarted with deploy/up.sh, and the
// run resumed. What must hold: no other process died, the episode in flight ended with a clear
// status, every episode trained before the kill is still in the log unchanged, and the run
// trains every planned episode.

#include "spikeservo/dds/topics.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/test_client.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <fstream>
#include <iostream>
#include <set>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using testing::ServiceSet;
using testing::TestClient;
using testing::shell_quote;

constexpr std::uint32_t kEpisodes = 8, kSteps = 60;
const std::vector<std::string> kSet{"physics", "camera", "expert", "snn_inference"};
// A short deadline, so a dead source is noticed in 25 x 0.1 s; paced at 100 steps/s so that a kill
// the test sends on seeing step 10 lands before step 40 even if the test reads its States 0.3 s
// late. Nothing here compares trajectories with a reference, so a deadline missed under load
// changes no assertion.
const std::map<std::string, std::string> kArgs{
    {"physics", "--set lockstep.await_features=true --set lockstep.command_deadline_s=0.1 "
                "--set lockstep.max_steps_per_s=100"}};

// Retries enough that a restart of any service fits in them: no planned episode is skipped.
std::string learner_command(const std::filesystem::path& dir, bool resume) {
  return testing::bin_path("spikeservo_snn_learner") + " --episodes " + std::to_string(kEpisodes) + " --dagger 0.5" +
         " --set curriculum.start_steps=" + std::to_string(kSteps) + " --set curriculum.end_steps=" + std::to_string(kSteps) +
         " --set snn.training.optimiser.lr=0.003 --set max_attempts=20 --set episode_timeout_s=5" +
         " --set connect_timeout_s=30 --run-dir " + shell_quote(dir.string()) + (resume ? " --resume" : "");
}

std::vector<nlohmann::json> trained(const std::vector<nlohmann::json>& log) {
  std::vector<nlohmann::json> out;
  for (const auto& l : log) {
    if (l["trained"].get<bool>()) out.push_back(l);
  }
  return out;
}

class FaultSuiteKill : public ::testing::TestWithParam<std::string> {};

TEST_P(FaultSuiteKill, KillingItMidTrainingAndRestartingItLosesNoCompletedEpisode) {
  const std::string victim = GetParam();
  ServiceSet services(kSet, kArgs);
  ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3)) << "camera, expert, the test";
  const auto dir = services.run_dir() / "train";
  const auto env = services.env_prefix() + " ";
  std::map<std::string, pid_t> pids;
  for (const auto& s : kSet) pids[s] = services.pid(s);

  auto learner = std::make_unique<testing::BackgroundProcess>(env + learner_command(dir, false), services.run_dir() / "l1.out",
                                                              services.run_dir() / "l1.err");
  // Mid-episode: a State past step 10 of an episode after the second one is in the log.
  std::optional<VehicleState> in_flight;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (!in_flight && std::chrono::steady_clock::now() < deadline && learner->running()) {
    const auto s = client.next_state(1000ms);
    if (s && !s->terminal && s->step >= 10 && s->step < kSteps - 20 &&
        testing::read_jsonl(dir / "train_log.jsonl").size() >= 2) {
      in_flight = s;
    }
  }
  ASSERT_TRUE(in_flight) << "training never got going: " << learner->err();
  const auto before = trained(testing::read_jsonl(dir / "train_log.jsonl"));
  if (victim == "snn_learner") {
    learner->kill_now();
  } else {
    ASSERT_TRUE(testing::sigkill(pids[victim]));
  }
  std::cout << "[fault] SIGKILL " << victim << " at episode " << in_flight->episode_id << " step " << in_flight->step
            << " with " << before.size() << " episodes trained\n";
  ::testing::Test::RecordProperty("faults_injected", 1);
  for (const auto& [svc, pid] : pids) {
    if (svc != victim) {
      EXPECT_TRUE(testing::alive(pid)) << svc << " died with " << victim << ":\n" << services.log(svc);
    }
  }

  // Restart: deploy/up.sh starts what is not running; a killed learner resumes from its checkpoint.
  if (victim != "snn_learner") {
    const auto up = testing::start_services(services, kSet, kArgs);
    ASSERT_EQ(up.exit_code, 0) << up.out << up.err;
    EXPECT_THAT(up.out, HasSubstr("started " + victim));
  }
  // The episode in flight ends with a clear status (physics's own, unless physics was the victim).
  if (victim != "physics") {
    const auto done = client.finished(in_flight->episode_id, 30s);
    ASSERT_TRUE(done) << "no EpisodeStatus(FINISHED) for the episode in flight";
    std::cout << "[fault] episode in flight ended " << to_string(done->outcome) << ": " << done->reason << "\n";
    if (victim == "snn_learner" || victim == "camera") {
      EXPECT_EQ(done->outcome, EpisodeOutcome::Completed);
    }
  }
  int code = victim == "snn_learner" ? 137 : learner->wait(120s);
  if (code != 0) {
    // The learner may stop rather than wait (physics gone): it says why and how to go on.
    if (victim != "snn_learner") {
      EXPECT_THAT(learner->err(), HasSubstr("--resume")) << "exit " << code;
      std::cout << "[fault] the learner stopped (exit " << code << "); resuming\n";
    }
    learner = std::make_unique<testing::BackgroundProcess>(env + learner_command(dir, true), services.run_dir() / "l2.out",
                                                           services.run_dir() / "l2.err");
    code = learner->wait(120s);
    EXPECT_THAT(learner->err(), HasSubstr("resumed"));
  }
  ASSERT_EQ(code, 0) << learner->out() << learner->err() << "\n--- physics\n" << services.log("physics")
                     << "\n--- expert\n" << services.log("expert") << "\n--- snn_inference\n"
                     << services.log("snn_inference") << "\n--- camera\n" << services.log("camera");

  const auto log = testing::read_jsonl(dir / "train_log.jsonl");
  const auto after = trained(log);
  std::set<std::uint32_t> indexes;
  for (const auto& l : after) EXPECT_TRUE(indexes.insert(l["index"].get<std::uint32_t>()).second) << "trained twice: " << l.dump();
  EXPECT_EQ(indexes.size(), kEpisodes) << "every planned episode trained, none skipped";
  ASSERT_GE(after.size(), before.size());
  for (std::size_t i = 0; i < before.size(); ++i) {
    EXPECT_EQ(after[i], before[i]) << "an episode trained before the kill changed or went missing";
  }
  std::size_t dropped = 0;
  for (const auto& l : log) {
    if (!l["trained"].get<bool>()) {
      ++dropped;
      EXPECT_FALSE(l["dropped"].get<std::string>().empty()) << l.dump();
      std::cout << "[fault] dropped attempt: " << l["dropped"].get<std::string>() << "\n";
    }
  }
  ::testing::Test::RecordProperty("dropped_attempts", static_cast<int>(dropped));
  ::testing::Test::RecordProperty("lost_episodes", static_cast<int>(kEpisodes - indexes.size()));
  EXPECT_NO_THROW(snn::load_weights(dir / "checkpoints" / "latest.safetensors"));
  for (const auto& s : kSet) {
    EXPECT_TRUE(testing::alive(services.pid(s))) << s << " is not running at the end:\n" << services.log(s);
  }
}

// SIGKILL of snn_inference while an evaluation flies its second pose: the evaluation stops with
// a message that says where and what to do, leaves the runs it recorded, writes no summary (nor
// keeps an earlier one); after a restart the same evaluation records those runs again byte for
// byte and completes.
constexpr std::uint32_t kEvalSteps = 200;  // 2 s a run at 100 steps/s: the kill lands in pose 2
// The evaluation's runs are compared byte for byte with a rerun's, so no step may miss its
// deadline under load: 0.5 s is 2,000 times a lockstep step on an idle machine. A dead source
// ends its run after 6 misses (3 s).
const std::map<std::string, std::string> kEvalArgs{
    {"physics", "--set lockstep.await_features=true --set lockstep.command_deadline_s=0.5 "
                "--set lockstep.source_lost_after_missed_steps=6 --set lockstep.max_steps_per_s=100"}};

TEST(FaultSuite, KillingSnnInferenceMidEvaluationStopsItClearlyAndARerunReproducesTheRecordedRuns) {
  ServiceSet services(kSet, kEvalArgs);
  ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3)) << "camera, expert, the test";
  const auto weights = services.run_dir() / "w.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 6 --out " + shell_quote(weights.string())).exit_code, 0);
  const auto first = services.run_dir() / "eval1", again = services.run_dir() / "eval2";
  std::filesystem::create_directories(first);
  std::ofstream(first / "summary.json") << "{\"from\": \"an earlier evaluation\"}\n";
  const auto evaluate = [&](const std::filesystem::path& out) {
    return services.env_prefix() + " " + testing::bin_path("spikeservo") + " evaluate --weights " + shell_quote(weights.string()) +
           " --poses 3 --steps " + std::to_string(kEvalSteps) + " --seed 4 --out " + shell_quote(out.string()) +
           " --set connect_timeout_s=30";
  };
  testing::BackgroundProcess eval(evaluate(first), services.run_dir() / "e1.out", services.run_dir() / "e1.err");
  // Mid-run of the second pose: pose 0's runs are written and a later episode is past step 10.
  const auto pose0_snn = first / "runs" / "pose000_snn.csv";
  std::optional<VehicleState> in_flight;
  std::uint32_t pose0_episode = 0;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (!in_flight && std::chrono::steady_clock::now() < deadline && eval.running()) {
    const auto s = client.next_state(1000ms);
    if (!s) continue;
    if (!std::filesystem::exists(pose0_snn)) {
      pose0_episode = s->episode_id;
    } else if (s->episode_id != pose0_episode && !s->terminal && s->step >= 10 && s->step < kEvalSteps / 2) {
      in_flight = s;
    }
  }
  ASSERT_TRUE(in_flight) << "the evaluation never reached its second pose: " << eval.err();
  ASSERT_TRUE(testing::sigkill(services.pid("snn_inference")));
  ::testing::Test::RecordProperty("faults_injected", 1);
  std::cout << "[fault] SIGKILL snn_inference during evaluation episode " << in_flight->episode_id << " step "
            << in_flight->step << "\n";

  EXPECT_EQ(eval.wait(90s), 3) << eval.out() << eval.err();
  // The pose it stopped at is the first without both runs on disk (pose 2, unless this test fell
  // far behind the 100 steps/s States); no later pose was flown.
  const auto csv = [&](const std::filesystem::path& dir, std::uint32_t pose, const char* c) {
    return dir / "runs" / fmt::format("pose{:03d}_{}.csv", pose, c);
  };
  std::uint32_t stopped = 0;
  while (stopped < 3 && std::filesystem::exists(csv(first, stopped, "snn"))) ++stopped;
  EXPECT_GE(stopped, 1U) << "pose 0's runs were written before the kill";
  ASSERT_LT(stopped, 3U) << "the kill came after the last run";
  EXPECT_THAT(eval.err(), HasSubstr(fmt::format("evaluation stopped at pose {} of 3", stopped + 1)));
  EXPECT_THAT(eval.err(), HasSubstr("run the evaluation again"));
  EXPECT_FALSE(std::filesystem::exists(first / "summary.json")) << "no summary of runs that did not all fly";
  EXPECT_FALSE(std::filesystem::exists(first / "summary.md"));
  for (std::uint32_t pose = stopped + 1; pose < 3; ++pose) {
    EXPECT_FALSE(std::filesystem::exists(csv(first, pose, "expert"))) << pose;
  }
  for (const auto& s : kSet) {
    if (s != "snn_inference") {
      EXPECT_TRUE(testing::alive(services.pid(s))) << s << " died:\n" << services.log(s);
    }
  }

  const auto up = testing::start_services(services, kSet, kEvalArgs);
  ASSERT_EQ(up.exit_code, 0) << up.out << up.err;
  EXPECT_THAT(up.out, HasSubstr("started snn_inference"));
  testing::BackgroundProcess rerun(evaluate(again), services.run_dir() / "e2.out", services.run_dir() / "e2.err");
  ASSERT_EQ(rerun.wait(120s), 0) << rerun.out() << rerun.err();
  EXPECT_TRUE(std::filesystem::exists(again / "summary.json"));
  std::size_t compared = 0;
  for (std::uint32_t pose = 0; pose <= stopped; ++pose) {
    for (const char* c : {"expert", "snn"}) {
      if (!std::filesystem::exists(csv(first, pose, c))) continue;
      EXPECT_EQ(testing::read_bytes(csv(again, pose, c)), testing::read_bytes(csv(first, pose, c))) << pose << " " << c;
      ++compared;
    }
  }
  EXPECT_GE(compared, 2U);
}

INSTANTIATE_TEST_SUITE_P(EachService, FaultSuiteKill,
                         ::testing::Values("physics", "camera", "expert", "snn_inference", "snn_learner"),
                         [](const auto& p) { return p.param; });

}  // namespace
}  // namespace spikeservo
