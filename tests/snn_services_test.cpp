// Multi-process tests of the SNN services: training over DDS with the camera in the
// loop, the runtime swap, resume after SIGKILL, corrupt weights, and a dead snn_inference.
// Real binaries started by deploy/up.sh, each test on a DDS domain of its own.

#include "spikeservo/dds/topics.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"
#include "spikeservo/testing/domain_lease.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/test_client.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <signal.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <iostream>
#include <future>
#include <thread>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using testing::CommandResult;
using testing::ServiceSet;
using testing::TestClient;
using testing::shell_quote;

// Discovery of each new CLI participant competes with five busy services for two cores when
// ctest runs tests in parallel; the CLI's 5 s defaults are for people, not for loaded CI.
const std::string kCliPatience = " --set connect_timeout_s=30 --set start_timeout_s=30 --set ack_timeout_s=30";

// Physics waits for the camera as well as the command, as in training (deploy/train.sh).
const std::string kPhysicsArgs = "--set lockstep.await_features=true";

nlohmann::json json_line(const CommandResult& r) {
  const auto j = nlohmann::json::parse(r.out, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << r.out << r.err;
  return j;
}

// Short, fast-learning training runs for tests: the paper's lr (1e-4) needs hundreds of episodes.
std::string learner_args(std::uint32_t episodes, std::uint32_t steps, const std::filesystem::path& run_dir) {
  return " --episodes " + std::to_string(episodes) + " --set curriculum.start_steps=" + std::to_string(steps) +
         " --set curriculum.end_steps=" + std::to_string(steps) + " --set snn.training.optimiser.lr=0.003" +
         " --set connect_timeout_s=20 --run-dir " + shell_quote(run_dir.string());
}

TEST(SnnServicesTest, ShortTrainingLowersTheLossPublishesWeightsAndInferencePicksThemUp) {
  ServiceSet services({"physics", "camera", "expert", "snn_inference"}, {{"physics", kPhysicsArgs}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  const auto dir = services.run_dir() / "train";
  const auto r = testing::run_command((services.env_prefix() + " ") + testing::bin_path("spikeservo_snn_learner") + learner_args(30, 100, dir),
                                      180s);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("30/30 100%")) << "the progress line reaches the end";

  const auto log = testing::read_jsonl(dir / "train_log.jsonl");
  ASSERT_EQ(log.size(), 30U);
  double first = 0, last = 0;
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(log[i]["trained"].get<bool>()) << log[i].dump();
    EXPECT_EQ(log[i]["steps_completed"], 100);
    EXPECT_EQ(log[i]["missed_deadlines"], 0) << "the expert answered every step";
    if (i < 5) first += log[i]["loss"]["bc"].get<double>() / 5;
    if (i >= 25) last += log[i]["loss"]["bc"].get<double>() / 5;
  }
  EXPECT_LT(last, 0.7 * first) << "behavioural-cloning loss of the first 5 vs the last 5 episodes";
  EXPECT_TRUE(std::filesystem::exists(dir / "checkpoints" / "latest.safetensors"));

  // Version 1 = the initial weights, then one per trained episode.
  const std::string inference_log = services.log("snn_inference");
  EXPECT_THAT(inference_log, HasSubstr("version 31"));
  TestClient client(services.domain());
  ASSERT_TRUE(client.node_matched("snn_inference", dds::topics::kSnnTelemetry, true, 1));
  const auto e = services.cli("episode --steps 20 --seed 5 --source snn" + kCliPatience);
  ASSERT_EQ(e.exit_code, 0) << e.out << e.err;
  std::vector<SnnTelemetrySample> telemetry;
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (telemetry.size() < 20 && std::chrono::steady_clock::now() < deadline) {
    for (const auto& t : client.take_telemetry()) telemetry.push_back(t);
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_EQ(telemetry.size(), 20U);
  for (const auto& t : telemetry) {
    EXPECT_EQ(t.weights_version, 31U) << "the SNN flies the newest weights";
    EXPECT_GT(t.compute_time_s, 0.0);
  }
  EXPECT_THAT(services.log("snn_inference"), HasSubstr("now flying weights version 31"));
}

TEST(SnnServicesTest, SelectSwitchesToTheSnnAtTheNextStepAndBackAtAnExactStepWithoutMissingADeadline) {
  char tmpl[] = "/tmp/spikeservo-weights-XXXXXX";
  const std::filesystem::path wdir = mkdtemp(tmpl);
  const auto weights = wdir / "w.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 3 --out " + shell_quote(weights.string())).exit_code, 0);
  ServiceSet services({"physics", "camera", "expert", "snn_inference"},
                      {{"physics", kPhysicsArgs + " --set lockstep.max_steps_per_s=50"},
                       {"snn_inference", "--weights " + weights.string()}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3));  // camera, expert, snn_inference
  ASSERT_TRUE(client.physics_matched(dds::topics::kSourceSelect, false, 1)) << "physics reads the test's selections";
  ASSERT_TRUE(client.writers_matched());

  constexpr std::uint32_t kSteps = 200, kSwitchAt = 20, kBackAt = 150;
  // The hand-back is scheduled for step 150 of this episode before it starts: a CLI started
  // mid-flight on a loaded machine could arrive after step 150 (it would then apply late).
  const auto back = services.cli("select expert --at-step " + std::to_string(kBackAt) + " --episode 4242" + kCliPatience);
  ASSERT_EQ(back.exit_code, 0) << back.err;
  auto episode = std::async(std::launch::async,
                            [&] { return services.cli("episode --steps 200 --seed 8 --episode-id 4242 --source expert" + kCliPatience); });
  std::vector<VehicleState> states;
  std::uint32_t asked_at = 0;
  double select_took_s = 0;
  while (auto s = client.next_state()) {
    if (s->episode_id != 4242) continue;
    states.push_back(*s);
    if (s->terminal) break;
    if (s->step == kSwitchAt) {
      asked_at = s->step;
      // From the already matched test client: a CLI process started mid-flight once needed more
      // than the whole 4 s episode on a loaded CI machine. The CLI's own path is the scheduled
      // hand-back above.
      const auto t0 = std::chrono::steady_clock::now();
      SourceSelect now;
      now.source = CommandSource::Snn;
      now.requested_by = "test";
      ASSERT_TRUE(client.select(now));
      select_took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
  }
  const auto r = episode.get();
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err << "\n--- physics log\n" << services.log("physics");
  const auto j = json_line(r);
  EXPECT_EQ(j["missed_deadlines"], 0) << services.log("physics");
  ASSERT_EQ(states.size(), kSteps + 1);
  // One handover to the SNN after the request, one back exactly at kBackAt.
  std::uint32_t first_snn = 0;
  while (first_snn < kSteps && states[first_snn].active_source != CommandSource::Snn) ++first_snn;
  ASSERT_LT(first_snn, kBackAt) << "the SNN never took over; the selection took " << select_took_s
                                << " s\n--- physics log\n" << services.log("physics");
  EXPECT_GT(first_snn, asked_at);
  for (std::uint32_t k = 0; k < kSteps; ++k) {
    const CommandSource want = k < first_snn ? CommandSource::Expert : k < kBackAt ? CommandSource::Snn : CommandSource::Expert;
    ASSERT_EQ(states[k].active_source, want) << "step " << k;
    ASSERT_EQ(states[k + 1].applied_source, want) << "State(k+1) records what drove step k = " << k;
    ASSERT_FALSE(states[k + 1].watchdog_active) << k;
  }
  std::filesystem::remove_all(wdir);
}

TEST(SnnServicesTest, ALearnerKilledMidRunAndResumedEndsWithTheWeightsOfAnUninterruptedRun) {
  ServiceSet services({"physics", "camera", "expert", "snn_inference"}, {{"physics", kPhysicsArgs}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  // DAgger per episode: half the episodes are flown by the SNN with the weights published after
  // the previous one, so the resumed run depends on inference's deterministic swaps too.
  const std::string args = " --dagger 0.5 --set snn.training.optimiser.lr=0.003";
  const auto full = services.run_dir() / "full", cut = services.run_dir() / "cut";
  const auto a = testing::run_command((services.env_prefix() + " ") + testing::bin_path("spikeservo_snn_learner") + learner_args(10, 60, full) + args, 120s);
  ASSERT_EQ(a.exit_code, 0) << a.err;

  // Started in the background (its own process group, killed on every path out of the test);
  // SIGKILLed once 4 episodes are in the log.
  testing::BackgroundProcess learner((services.env_prefix() + " ") + testing::bin_path("spikeservo_snn_learner") +
                                         learner_args(10, 60, cut) + args,
                                     services.run_dir() / "cut.out", services.run_dir() / "cut.err");
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < deadline && learner.running() &&
         testing::read_jsonl(cut / "train_log.jsonl").size() < 4) {
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(learner.running()) << learner.err();
  learner.kill_now();
  ASSERT_LT(testing::read_jsonl(cut / "train_log.jsonl").size(), 10U) << "killed before the end";

  const auto b = testing::run_command((services.env_prefix() + " ") + testing::bin_path("spikeservo_snn_learner") + learner_args(10, 60, cut) + args +
                                          " --resume",
                                      120s);
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_THAT(b.err, HasSubstr("resumed"));
  const auto wa = testing::read_bytes(full / "checkpoints" / "latest.safetensors");
  const auto wb = testing::read_bytes(cut / "checkpoints" / "latest.safetensors");
  ASSERT_FALSE(wa.empty());
  EXPECT_TRUE(wa == wb) << "final weights differ from the uninterrupted run";
  // A dropped attempt (a sample late on a loaded machine) is re-run with the same plan, so only
  // the trained lines must agree; the dropped ones are shown.
  auto trained = [](const std::vector<nlohmann::json>& log) {
    std::vector<nlohmann::json> out;
    for (const auto& l : log) {
      if (l["trained"].get<bool>()) {
        out.push_back(l);
      } else {
        std::cout << "dropped attempt: " << l.dump() << "\n";
      }
    }
    return out;
  };
  const auto la = trained(testing::read_jsonl(full / "train_log.jsonl")), lb = trained(testing::read_jsonl(cut / "train_log.jsonl"));
  ASSERT_EQ(la.size(), 10U);
  ASSERT_EQ(lb.size(), 10U);
  int snn_flown = 0;
  for (std::size_t i = 0; i < la.size(); ++i) {
    EXPECT_EQ(la[i]["index"], lb[i]["index"]);
    EXPECT_EQ(la[i]["loss"], lb[i]["loss"]) << "episode " << i;
    EXPECT_EQ(la[i]["final_error"], lb[i]["final_error"]) << "episode " << i;
    snn_flown += la[i]["snn_steps"].get<int>() > 0;
  }
  EXPECT_GT(snn_flown, 0) << "the SNN flew some episodes";
}

TEST(SnnServicesTest, CorruptWeightsAreRejectedClearlyAndTheOldWeightsKeepFlying) {
  char tmpl[] = "/tmp/spikeservo-weights-XXXXXX";
  const std::filesystem::path wdir = mkdtemp(tmpl);
  const auto good = wdir / "good.safetensors", bad = wdir / "bad.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 4 --out " + shell_quote(good.string())).exit_code, 0);
  auto blob = testing::read_bytes(good);
  blob.resize(blob.size() / 2);  // truncated
  std::ofstream(bad, std::ios::binary).write(reinterpret_cast<const char*>(blob.data()), static_cast<std::streamsize>(blob.size()));

  // A corrupt file at start: exit 2, one clear line, no service left running.
  const auto start = testing::run_command(testing::bin_path("spikeservo_snn_inference") + " --domain 0 --weights " + shell_quote(bad.string()), 30s);
  EXPECT_EQ(start.exit_code, 2) << start.err;
  EXPECT_THAT(start.err, HasSubstr(bad.string()));

  ServiceSet services({"physics", "camera", "expert", "snn_inference"},
                      {{"physics", kPhysicsArgs}, {"snn_inference", "--weights " + good.string()}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3));

  auto fly = [&](std::uint32_t id) {
    const auto r = services.cli("episode --steps 60 --seed 21 --source snn --episode-id " + std::to_string(id) + kCliPatience);
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err << "\n--- physics log\n" << services.log("physics");
    return json_line(r);
  };
  const auto before = fly(501);

  // A corrupt file through the CLI: refused before anything is published.
  const auto pub = services.cli("weights publish " + shell_quote(bad.string()) + " --version 7");
  EXPECT_EQ(pub.exit_code, 2) << pub.out << pub.err;
  EXPECT_THAT(pub.err, HasSubstr(bad.string()));
  // A corrupt message on the topic: a flipped bit under a stale CRC.
  auto packet = snn::make_weights_packet(testing::read_bytes(good), 9, 0, "corrupt");
  packet.blob[packet.blob.size() / 2] ^= 0x01;
  ASSERT_TRUE(client.publish_weights(packet));
  const auto after = fly(502);
  EXPECT_EQ(after["final_pos_m"], before["final_pos_m"]) << "the same weights flew both episodes";
  EXPECT_EQ(after["missed_deadlines"], 0);
  EXPECT_THAT(services.log("snn_inference"), HasSubstr("rejected SnnWeights version 9"));
  EXPECT_THAT(services.log("snn_inference"), HasSubstr("CRC-32 mismatch"));
  std::filesystem::remove_all(wdir);
}

TEST(SnnServicesTest, KillingSnnInferenceWhileItFliesEndsTheEpisodeAsSourceLostWithTheVehicleHeld) {
  char tmpl[] = "/tmp/spikeservo-weights-XXXXXX";
  const std::filesystem::path wdir = mkdtemp(tmpl);
  const auto weights = wdir / "w.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 3 --out " + shell_quote(weights.string())).exit_code, 0);
  ServiceSet services({"physics", "camera", "expert", "snn_inference"},
                      // 0.1 s: before the kill, a source-lost ending needs 25 misses in a row, a 2.5 s stall
                      // of snn_inference, which a loaded machine does not cause (at 0.02 s, 0.5 s would do).
                      {{"physics", kPhysicsArgs + " --set lockstep.max_steps_per_s=200 --set lockstep.command_deadline_s=0.1"},
                       {"snn_inference", "--weights " + weights.string()}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  auto client = std::make_unique<TestClient>(services.domain());
  ASSERT_TRUE(client->physics_matched(dds::topics::kState, true, 3));
  const pid_t inference = services.pid("snn_inference");

  auto episode = std::async(std::launch::async,
                            [&] { return services.cli("episode --steps 400 --seed 2 --episode-id 9090 --source snn" + kCliPatience); });
  std::vector<VehicleState> states;
  while (auto s = client->next_state()) {
    if (s->episode_id != 9090) continue;
    states.push_back(*s);
    if (s->step == 30 && !s->terminal) {
      ASSERT_EQ(kill(inference, SIGKILL), 0);
    }
    if (s->terminal) break;
  }
  const auto r = episode.get();
  EXPECT_NE(r.exit_code, 0) << "the episode did not complete";
  const auto j = json_line(r);
  EXPECT_EQ(j["status"], "source_lost") << r.out;
  EXPECT_THAT(j["reason"].get<std::string>(), HasSubstr("no command from snn for 25 consecutive steps"));
  ASSERT_GE(states.size(), 30U);
  // It ended 25 steps after the SNN's last answer (however late the kill landed), not at step 400.
  std::uint32_t last_answered = 0;
  for (const auto& s : states) {
    if (s.applied_source == CommandSource::Snn) last_answered = s.step - 1;
  }
  EXPECT_LT(states.back().step, 400U);
  EXPECT_EQ(states.back().step, last_answered + 1 + 25) << "the SNN's last answer drove step " << last_answered;
  const VehicleState& last = states.back();
  EXPECT_TRUE(last.terminal);
  EXPECT_TRUE(last.watchdog_active);
  EXPECT_FALSE(last.crashed);
  // Held: the watchdog's zero-velocity setpoint, not a fall.
  EXPECT_LT(std::abs(last.body.v_W.z()), 0.1);
  EXPECT_GT(last.body.p_W.z(), 0.5);
  client.reset();
  std::filesystem::remove_all(wdir);
}

TEST(SnnServicesTest, PerStepDaggerMixesBothSourcesInOneEpisodeAndStillTrainsOnEveryStep) {
  ServiceSet services({"physics", "camera", "expert", "snn_inference"}, {{"physics", kPhysicsArgs}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3));
  const auto dir = services.run_dir() / "dagger";
  auto learner = std::async(std::launch::async, [&] {
    return testing::run_command((services.env_prefix() + " ") + testing::bin_path("spikeservo_snn_learner") + learner_args(3, 80, dir) +
                                    " --dagger 0.5 --set dagger.mode=step",
                                120s);
  });
  // Per episode: which sources drove (State(k+1).applied_source is what drove step k).
  std::map<std::uint32_t, std::set<CommandSource>> drove;
  std::uint32_t terminals = 0, watchdog_steps = 0;
  while (terminals < 3) {
    const auto st = client.next_state(30000ms);
    if (!st) break;
    if (st->step > 0) drove[st->episode_id].insert(st->applied_source);
    watchdog_steps += st->watchdog_active ? 1 : 0;
    terminals += st->terminal ? 1 : 0;
  }
  const auto r = learner.get();
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(drove.size(), 3U);
  for (const auto& [id, sources] : drove) {
    EXPECT_EQ(sources, (std::set<CommandSource>{CommandSource::Expert, CommandSource::Snn})) << "episode " << id;
  }
  EXPECT_EQ(watchdog_steps, 0U) << "every scheduled source answered in time";
  const auto log = testing::read_jsonl(dir / "train_log.jsonl");
  ASSERT_EQ(log.size(), 3U);
  for (const auto& l : log) {
    EXPECT_TRUE(l["trained"].get<bool>()) << l.dump();
    EXPECT_GT(l["snn_steps"].get<int>(), 10);
    EXPECT_LT(l["snn_steps"].get<int>(), 70);
  }
}

TEST(SnnServicesTest, ALearnerWithoutPhysicsFailsClearlyAfterItsConnectTimeout) {
  testing::DomainLease lease;
  const testing::TempDir dir("spikeservo-learner");
  const auto r = testing::run_command("SPIKESERVO_DOMAIN=" + std::to_string(lease.id()) + " " +
                                          testing::bin_path("spikeservo_snn_learner") + " --set connect_timeout_s=1 --run-dir " +
                                          shell_quote(dir.path().string()),
                                      30s);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err + r.out, HasSubstr("no worker found on DDS domain " + std::to_string(lease.id())));
  EXPECT_THAT(r.err + r.out, HasSubstr("the default namespace: no physics (EpisodeRequest reader; no NodeStatus from physics)"));
}

TEST(SnnServicesTest, AForeignCommandWriterDoesNotStandInForTheExpertTheLearnerWaitsForItByName) {
  ServiceSet services({"physics", "camera"}, {{"physics", kPhysicsArgs}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient foreign(services.domain());  // a Command writer on the expert's topic, no NodeStatus
  ASSERT_TRUE(foreign.writers_matched());
  const testing::TempDir dir("spikeservo-learner");
  const auto r = testing::run_command((services.env_prefix() + " ") + testing::bin_path("spikeservo_snn_learner") +
                                          " --episodes 2 --set connect_timeout_s=15 --run-dir " + shell_quote(dir.path().string()),
                                      90s);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_THAT(r.err + r.out, HasSubstr("the default namespace: no expert (Command writer; no NodeStatus from expert)"));
  const auto log = dir.path() / "train_log.jsonl";
  EXPECT_TRUE(!std::filesystem::exists(log) || testing::read_jsonl(log).empty()) << "no episode was flown";
}

TEST(SnnServicesTest, SnnInferenceWithoutWeightsDoesNotAnswerSoTheWatchdogHoldsAndTheEpisodeEndsSourceLost) {
  ServiceSet services({"physics", "camera", "snn_inference"}, {{"physics", kPhysicsArgs + " --set lockstep.command_deadline_s=0.02"}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  const auto r = services.cli("episode --steps 200 --seed 4 --source snn" + kCliPatience);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  const auto j = json_line(r);
  EXPECT_EQ(j["status"], "source_lost");
  EXPECT_EQ(j["steps"], 25);
  EXPECT_EQ(j["missed_deadlines"], 25);
  EXPECT_THAT(services.log("snn_inference"), HasSubstr("no weights to fly"));
}

TEST(SnnServicesTest, TheFlySnnProfileStartsTheSetWithTheWeightsAndSelectsTheSnn) {
  char tmpl[] = "/tmp/spikeservo-weights-XXXXXX";
  const std::filesystem::path wdir = mkdtemp(tmpl);
  const auto weights = wdir / "w.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 6 --out " + shell_quote(weights.string())).exit_code, 0);
  ServiceSet services({"fly-snn", "--weights", weights.string()});
  ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err;
  EXPECT_THAT(services.up_result().out, HasSubstr("profile fly-snn"));
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3));  // camera, expert, snn_inference
  // `--source none` keeps the selection the profile made.
  const auto r = services.cli("episode --steps 40 --seed 4 --source none --episode-id 616" + kCliPatience);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  std::uint32_t snn_steps = 0;
  while (auto st = client.next_state(5000ms)) {
    if (st->episode_id != 616) continue;
    if (st->terminal) break;
    EXPECT_EQ(st->active_source, CommandSource::Snn) << "step " << st->step;
    ++snn_steps;
  }
  EXPECT_EQ(snn_steps, 40U);
  EXPECT_THAT(services.log("snn_inference"), HasSubstr(weights.string()));
  std::filesystem::remove_all(wdir);
}

TEST(SnnServicesTest, EvaluateFliesBothControllersFromTheSamePosesAndTheReportDrawsEveryFigure) {
  char tmpl[] = "/tmp/spikeservo-weights-XXXXXX";
  const std::filesystem::path wdir = mkdtemp(tmpl);
  const auto weights = wdir / "w.safetensors";
  ASSERT_EQ(testing::run_command(testing::bin_path("spikeservo-snn") + " init --seed 2 --out " + shell_quote(weights.string())).exit_code, 0);
  // A frame on (nearly) every step, and physics paced to 100 steps/s, so that the evaluator's
  // choice of frames does not depend on timing (unpaced, a loaded CI machine once let it read only
  // 2 of the latched depth-1 frames of a run).
  ServiceSet services({"physics", "camera", "expert", "snn_inference"},
                      {{"physics", kPhysicsArgs + " --set lockstep.max_steps_per_s=100"},
                       {"camera", "--set image.max_rate_hz=1000"}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  const auto out = services.run_dir() / "eval";
  const auto r = services.cli("evaluate --weights " + shell_quote(weights.string()) + " --poses 2 --steps 80 --seed 9 --out " +
                                  shell_quote(out.string()) + kCliPatience,
                              120s);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("| runs | 2 | 2 |"));
  std::ifstream f(out / "summary.json");
  const auto s = nlohmann::json::parse(f);
  ASSERT_EQ(s["runs"].size(), 4U);
  std::map<int, std::vector<nlohmann::json>> by_pose;
  for (const auto& run : s["runs"]) {
    EXPECT_EQ(run["success"].get<bool>(), run["final_error_m"].get<double>() < 0.10 && run["outcome"] == "completed")
        << run.dump();
    EXPECT_EQ(run["missing_samples"], 0);
    by_pose[run["pose"].get<int>()].push_back(run);
    const auto csv = out / "runs" / fmt::format("pose{:03d}_{}.csv", run["pose"].get<int>(), run["controller"].get<std::string>());
    std::ifstream c(csv);
    const auto lines = std::count(std::istreambuf_iterator<char>(c), std::istreambuf_iterator<char>(), '\n');
    EXPECT_EQ(lines, run["steps"].get<int>() + 1) << csv << ": a header and one line per step";
  }
  ASSERT_EQ(by_pose.size(), 2U);
  for (const auto& [pose, runs] : by_pose) {
    ASSERT_EQ(runs.size(), 2U);
    EXPECT_EQ(runs[0]["p0"], runs[1]["p0"]) << "both controllers start from the same pose";
    for (const auto& run : runs) {
      const bool snn = run["controller"] == "snn";
      EXPECT_EQ(run["mean_rate"].is_null(), !snn) << "spike metrics only for the SNN";
      EXPECT_EQ(run["snn_energy_nj_per_step"].is_null(), !snn);
    }
  }
  EXPECT_DOUBLE_EQ(s["expert"]["success_rate"].get<double>(), 0.0) << "80 steps are too few to arrive";
  EXPECT_TRUE(std::filesystem::exists(out / "summary.md"));
  // summary.json judges the quality targets; 80 steps never reach step 300, so tracking cannot be met.
  ASSERT_TRUE(s.contains("targets")) << s.dump();
  EXPECT_EQ(s["targets"].size(), 9U);
  EXPECT_FALSE(s["tracking"]["met"].get<bool>());
  EXPECT_EQ(s["tracking"]["steps_compared"].get<int>(), 0);

  // Camera frames from each controller's run of the first pose only, spread over the run.
  std::map<std::string, std::vector<int>> frame_steps;
  for (const auto& e : std::filesystem::directory_iterator(out / "frames")) {
    const std::string name = e.path().filename().string();
    EXPECT_EQ(name.rfind("pose000_", 0), 0U) << name;
    const auto png = testing::read_bytes(e.path());
    ASSERT_GT(png.size(), 1000U) << name;
    EXPECT_EQ(std::string(png.begin() + 1, png.begin() + 4), "PNG") << name;
    frame_steps[name.substr(8, name.find("_step") - 8)].push_back(std::stoi(name.substr(name.find("_step") + 5)));
  }
  for (const auto& run : by_pose[0]) {
    const std::string c = run["controller"].get<std::string>();
    const int flown = run["steps"].get<int>();  // a random SNN may crash early
    auto& steps = frame_steps[c];
    std::sort(steps.begin(), steps.end());
    ASSERT_GE(steps.size(), std::min<std::size_t>(4, static_cast<std::size_t>(flown))) << c;
    EXPECT_LE(steps.size(), 8U) << c;
    EXPECT_GE(steps.back(), flown / 2) << c << ": frames from the whole run, not only its start";
  }

  // The report: every figure a non-empty PNG, all embedded in one page.
  const auto rep = services.cli("report " + shell_quote(out.string()), 120s);
  ASSERT_EQ(rep.exit_code, 0) << rep.out << rep.err;
  const char* figures[] = {"fig2_trajectory", "fig3_tracking_error", "fig4_position", "fig5_commands",
                           "fig6_jerk",       "fig7_spike_rate",     "fig8_random_poses"};
  for (const char* name : figures) {
    const auto png = testing::read_bytes(out / "figures" / (std::string(name) + ".png"));
    ASSERT_GT(png.size(), 1000U) << name;
    EXPECT_EQ(std::string(png.begin() + 1, png.begin() + 4), "PNG") << name;
  }
  std::ifstream page_in(out / "report.html");
  const std::string page((std::istreambuf_iterator<char>(page_in)), std::istreambuf_iterator<char>());
  std::size_t embedded = 0;
  for (auto at = page.find("data:image/png;base64,"); at != std::string::npos; at = page.find("data:image/png;base64,", at + 1)) {
    ++embedded;
  }
  const std::size_t frames_shown = std::min<std::size_t>(frame_steps["expert"].size(), 4) +
                                   std::min<std::size_t>(frame_steps["snn"].size(), 4);
  EXPECT_EQ(embedded, std::size(figures) + frames_shown) << "every figure and up to 4 frames per controller";
  EXPECT_THAT(page, HasSubstr("<table>"));
  EXPECT_THAT(page, HasSubstr("<th>quality target</th>"));
  EXPECT_THAT(page, HasSubstr("<td>median final |error| x</td>")) << "an escaped | stays inside its cell";

  // The same evaluation with the closed loop in this process records the same runs byte for byte.
  const auto local_out = services.run_dir() / "eval-in-process";
  const auto local = testing::run_command(testing::bin_path("spikeservo") + " evaluate --in-process --weights " +
                                              shell_quote(weights.string()) + " --poses 2 --steps 80 --seed 9 --out " +
                                              shell_quote(local_out.string()),
                                          120s);
  ASSERT_EQ(local.exit_code, 0) << local.err;
  for (const auto& run : s["runs"]) {
    const auto name = fmt::format("pose{:03d}_{}.csv", run["pose"].get<int>(), run["controller"].get<std::string>());
    EXPECT_TRUE(testing::read_bytes(out / "runs" / name) == testing::read_bytes(local_out / "runs" / name)) << name;
  }

  // A corrupt weights file: exit 2 before anything flies.
  const auto bad = services.cli("evaluate --weights /etc/hostname --poses 1 --out " + shell_quote((out / "bad").string()));
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(out / "bad"));
  std::filesystem::remove_all(wdir);
}

// deploy/run.sh with `args` on a domain of its own, into a temporary run directory that goes
// away with it (on a failed assertion too). It skips setup and build: the suite has built, and a
// rebuild here would relink binaries that the tests running beside it are executing.
struct MainJob {
  explicit MainJob(const std::string& args, std::chrono::seconds timeout = 180s)
      : dir(make_dir()),
        result(testing::run_command("SPIKESERVO_DOMAIN=" + std::to_string(lease.id()) + " SPIKESERVO_EXIT_WITH_PID=" +
                                        std::to_string(getpid()) + " SPIKESERVO_SKIP_SETUP_BUILD=1 SPIKESERVO_BUILD_DIR=" +
                                        shell_quote(ServiceSet::build_dir().string()) + " bash " +
                                        shell_quote((ServiceSet::source_dir() / "deploy" / "run.sh").string()) + " " +
                                        args + " --run-dir " + shell_quote(dir.string()),
                                    timeout)) {}
  ~MainJob() { std::filesystem::remove_all(dir); }
  MainJob(const MainJob&) = delete;
  MainJob& operator=(const MainJob&) = delete;

  static std::filesystem::path make_dir() {
    char tmpl[] = "/tmp/spikeservo-main-XXXXXX";
    return mkdtemp(tmpl);
  }

  testing::DomainLease lease;
  std::filesystem::path dir;
  testing::CommandResult result;
};

TEST(SnnServicesTest, TheMainJobSmokeRunTrainsEvaluatesReportsAndStopsEverything) {
  const MainJob job("--smoke");
  const auto& r = job.result;
  const auto& dir = job.dir;
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("| success (final error < 0.1 m, no crash) |"));
  EXPECT_THAT(r.out, HasSubstr("report: " + (dir / "eval" / "report.html").string()));
  const auto text = [&](const char* name) {
    const auto bytes = testing::read_bytes(dir / "train" / name);
    return std::string(bytes.begin(), bytes.end());
  };
  // One line per attempt: a fifth means an attempt was re-run (each line says why it was dropped).
  EXPECT_EQ(testing::read_jsonl(dir / "train" / "train_log.jsonl").size(), 4U)
      << text("train_log.jsonl") << "\n--- snn_learner.log\n" << text("snn_learner.log");
  EXPECT_TRUE(std::filesystem::exists(dir / "train" / "checkpoints" / "latest.safetensors"));
  EXPECT_GT(std::filesystem::file_size(dir / "eval" / "report.html"), 10000U);
  // Every service it started is gone: no process left with this test's domain in its environment
  // (down.sh deletes the pid files, so those cannot tell).
  const std::string marker = "SPIKESERVO_DOMAIN=" + std::to_string(job.lease.id());
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string pid = e.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos || pid == std::to_string(getpid())) continue;
    std::ifstream env(e.path() / "environ");
    std::string var;
    while (std::getline(env, var, '\0')) {
      if (var != marker) continue;
      std::ifstream cmd(e.path() / "cmdline");
      std::string name;
      std::getline(cmd, name, '\0');
      EXPECT_EQ(name.find("spikeservo_"), std::string::npos) << "still running: pid " << pid << " " << name;
    }
  }
}

TEST(SnnServicesTest, ThePaperRecipeRunsTheMemorylessReadoutInTheLearnerInferenceAndEvaluator) {
  // --paper sets the model back to the paper's in three processes; had any of them kept
  // deploy/config's model, snn_inference would refuse the learner's weights or evaluate the file.
  // Two training seeds: the second one trains and flies the same way, and the seeds' table has both.
  const MainJob job("--paper --smoke --seeds 2", 360s);  // this order once dropped the loss keys
  const auto& r = job.result;
  const auto& dir = job.dir;
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_THAT(r.out, HasSubstr("the paper's Algorithm 1"));
  EXPECT_THAT(r.out, HasSubstr("Training seeds 1 to 2, each evaluated on the same 1 held-out poses"));
  EXPECT_THAT(r.out, HasSubstr("| paper | 2 of 2 |"));
  const auto seeds = nlohmann::json::parse(testing::read_bytes(dir / "seeds.json"));
  ASSERT_EQ(seeds["recipes"].size(), 1U);
  EXPECT_EQ(seeds["recipes"][0]["finished"], 2);
  for (const auto& run : seeds["recipes"][0]["runs"]) EXPECT_EQ(run["status"], "done") << run.dump();
  // The second seed's weights are its own training's, flown from the first seed's poses.
  EXPECT_NE(testing::read_bytes(dir / "train" / "checkpoints" / "latest.safetensors"),
            testing::read_bytes(dir / "seed2" / "train" / "checkpoints" / "latest.safetensors"));
  const auto first = nlohmann::json::parse(testing::read_bytes(dir / "eval" / "summary.json"));
  const auto second = nlohmann::json::parse(testing::read_bytes(dir / "seed2" / "eval" / "summary.json"));
  EXPECT_EQ(first["seed"], second["seed"]);
  EXPECT_EQ(first["runs"][0]["p0"], second["runs"][0]["p0"]);
  const auto mean_x = seeds["recipes"][0]["stats"]["median_error_x_cm"]["mean"].get<double>();
  EXPECT_NEAR(mean_x, 50.0 * (first["snn"]["final_error_abs_m"]["x"]["median"].get<double>() +
                              second["snn"]["final_error_abs_m"]["x"]["median"].get<double>()), 1e-9);
  const auto w = snn::load_weights(dir / "train" / "checkpoints" / "latest.safetensors");
  EXPECT_DOUBLE_EQ(w.model.output_decay, 0.0);
  EXPECT_EQ(w.model.v_max_mps, Eigen::Vector3d(0.35, 0.35, 0.25));
  for (const auto& l : testing::read_jsonl(dir / "train" / "train_log.jsonl")) {
    EXPECT_EQ(l["snn_steps"].get<int>(), 0) << "behavioural cloning only: the expert flies every step";
    if (l.value("trained", false)) {
      EXPECT_EQ(l.value("lr", -1.0), 1e-4) << "the paper's constant rate";
    }
  }
  // The training section the learner ran with, as its checkpoint records it: the paper's loss.
  const auto state = testing::read_bytes(dir / "train" / "checkpoints" / "training_state.safetensors");
  const std::string header(state.begin(), state.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(state.size(), 65536)));
  for (const char* key : {"rate_penalty: episode", "rate_high: 0.18", "jerk_weight: 0.02", "rate_weight: 0.01", "lr: 0.0001",
                          "lr_decay_episodes: 0"}) {
    EXPECT_THAT(header, HasSubstr(key));
  }
  EXPECT_EQ(w.model.output_stages, 1);
  EXPECT_EQ(w.model.internal_steps, 8);
  EXPECT_EQ(w.model.command_limit_mps, Eigen::Vector3d::Zero());
  EXPECT_EQ(w.model.prime_steps, 0) << "the paper starts from rest";
  EXPECT_DOUBLE_EQ(w.model.tau_syn_inv_per_s, 5.0) << "paper 2.2";
  std::ifstream f(dir / "eval" / "summary.json");
  EXPECT_EQ(nlohmann::json::parse(f)["snn"]["runs"].get<int>(), 1);
}

TEST(SnnServicesTest, ALearnerWhosePhysicsDiesStopsWithAnErrorInsteadOfSkippingTheRestOfTheRun) {
  ServiceSet services({"physics", "camera", "expert"}, {{"physics", kPhysicsArgs}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  const auto dir = services.run_dir() / "orphan";
  auto learner = std::async(std::launch::async, [&] {
    return testing::run_command((services.env_prefix() + " ") + testing::bin_path("spikeservo_snn_learner") + learner_args(50, 100, dir), 120s);
  });
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < deadline && testing::read_jsonl(dir / "train_log.jsonl").size() < 3) {
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_EQ(kill(services.pid("physics"), SIGKILL), 0);
  const auto r = learner.get();
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("physics"));
  EXPECT_THAT(r.err, HasSubstr("--resume"));
  const auto log = testing::read_jsonl(dir / "train_log.jsonl");
  EXPECT_LT(log.size(), 10U) << "it stopped; it did not skip through the remaining plans";
  for (const auto& l : log) {
    EXPECT_EQ(l.value("dropped", "").find("skipped"), std::string::npos) << "no plan was given up: " << l.dump();
  }
}

}  // namespace
}  // namespace spikeservo
