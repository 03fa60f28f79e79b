// Multi-process tests: the real service binaries, started by deploy/up.sh, over real DDS on a
// DDS domain of each test's own. See tests/support/service_set.hpp for cleanup guarantees.

#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/shm_files.hpp"
#include "spikeservo/testing/test_client.hpp"

#include <algorithm>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/NodeStatusPubSubTypes.h>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <future>
#include <thread>
#include <limits>
#include <optional>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
namespace wire = spikeservo::msg;
using testing::ServiceSet;
using testing::TestClient;
using testing::expect_bit_identical;
using testing::same_bits;

class LockstepTest : public ::testing::Test {
 protected:
  LockstepTest()
      : world_(config::load_file<WorldConfig>(config_dir() / "world.yaml")),
        physics_(config::load_file<physics::PhysicsConfig>(config_dir() / "physics.yaml")),
        expert_(config::load_file<expert::ExpertConfig>(config_dir() / "expert.yaml")) {}

  static nlohmann::json parse_line(const testing::CommandResult& r) {
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "one JSON line: " << r.out << r.err;
    return nlohmann::json::parse(r.out);
  }

  // A participant of the default profile on `domain` that is no spikeservo service: a foreigner.
  static dds::ParticipantOptions foreign_options(int domain, std::string name) {
    dds::ParticipantOptions o;
    o.domain_id = domain;
    o.name = std::move(name);
    return o;
  }

  EpisodeRequest request(std::uint64_t seed, std::uint32_t steps, std::uint32_t id) const {
    return seeded_request(id, seed, steps, world_.task);
  }

  WorldConfig world_;
  physics::PhysicsConfig physics_;
  expert::ExpertConfig expert_;
};

TEST_F(LockstepTest, FiveSeededEpisodesEndWithinFiveCentimetresWithNoMissedDeadlines) {
  ServiceSet services({"physics", "expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err;
  for (int seed = 1; seed <= 5; ++seed) {
    const auto r = services.cli("episode --steps 600 --seed " + std::to_string(seed));
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const auto j = parse_line(r);
    EXPECT_EQ(j["status"], "completed");
    EXPECT_EQ(j["steps"], 600);
    EXPECT_LT(j["final_error_m"].get<double>(), 0.05) << j.dump();
    EXPECT_EQ(j["missed_deadlines"], 0);
    EXPECT_EQ(j["rejected_commands"], 0);
    EXPECT_EQ(j["transport"], "dds");
  }
}

TEST_F(LockstepTest, MultiProcessRunIsBitIdenticalToTheInProcessRun) {
  ServiceSet services({"physics", "expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 2)) << "physics must also see the test's reader";
  ASSERT_TRUE(client.writers_matched());

  const EpisodeRequest req = request(11, 300, 4242);
  auto cli = std::async(std::launch::async, [&] {
    return services.cli("episode --steps 300 --seed 11 --episode-id 4242");
  });
  std::vector<VehicleState> over_dds;
  while (auto s = client.next_state()) {
    if (s->episode_id != req.episode_id) continue;
    over_dds.push_back(*s);
    if (s->terminal) break;
  }
  const auto r = cli.get();
  ASSERT_EQ(r.exit_code, 0) << r.err;

  harness::InProcessHarness h(world_, physics_, expert_);
  const auto ref = h.run(req);
  ASSERT_EQ(over_dds.size(), ref.states.size());
  ASSERT_EQ(over_dds.size(), 301U);
  for (std::size_t i = 0; i < ref.states.size(); ++i) expect_bit_identical(over_dds[i], ref.states[i]);
  EXPECT_TRUE(same_bits(parse_line(r)["final_pos_m"][0].get<double>(), ref.status.final_p_W.x()));
}

// The test is the EXTERNAL source. Physics hands over from the expert at a scheduled step, and
// back to the expert at the very next step after a next-step selection reaches it.
TEST_F(LockstepTest, SwitchingToAnExternalSourceTakesEffectAtExactlyTheNextStep) {
  ServiceSet services({"physics", "expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 2));
  ASSERT_TRUE(client.physics_matched(dds::topics::kCommand, false, 2));
  ASSERT_TRUE(client.physics_matched(dds::topics::kSourceSelect, false, 1));
  ASSERT_TRUE(client.writers_matched());

  constexpr std::uint32_t kId = 777, kHandOver = 40, kHandBack = 80, kSteps = 120;
  auto external = [](const VehicleState& s) {
    return VelocityCommand{s.episode_id, s.step, CommandSource::External,
                           {0.15, 0.1 * std::cos(0.2 * s.step), -0.05}, 0.0};
  };
  ASSERT_TRUE(client.select(SourceSelect{CommandSource::External, kId, kHandOver, "test"}));
  ASSERT_TRUE(client.request(request(5, kSteps, kId)));

  std::vector<VehicleState> states;
  while (auto s = client.next_state()) {
    if (s->episode_id != kId) continue;
    states.push_back(*s);
    if (s->terminal) break;
    if (s->step == kHandBack) {
      // Physics is waiting for this step's EXTERNAL command; the selection is acknowledged first.
      ASSERT_TRUE(client.select(SourceSelect{CommandSource::Expert, 0, SourceSelect::kNextStep, "test"}));
    }
    client.command(external(*s));  // every source answers every State
  }
  const auto done = client.finished(kId);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->outcome, EpisodeOutcome::Completed);
  EXPECT_EQ(done->missed_deadlines, 0U) << services.log("physics");
  ASSERT_EQ(states.size(), kSteps + 1);
  for (const auto& s : states) {
    if (s.terminal) continue;
    const CommandSource want =
        s.step < kHandOver ? CommandSource::Expert : s.step <= kHandBack ? CommandSource::External : CommandSource::Expert;
    ASSERT_EQ(s.active_source, want) << "step " << s.step;
    if (s.step > 0) {
      const auto& prev = states[s.step - 1];
      ASSERT_EQ(s.applied_source, prev.active_source) << "step " << s.step;
      if (prev.active_source == CommandSource::External) {
        ASSERT_EQ(s.applied_v_W, external(prev).v_W) << s.step;
      }
    }
  }
  // And the same episode in process, with the same handovers, matches bit for bit.
  harness::InProcessHarness h(world_, physics_, expert_);
  h.set_provider(CommandSource::External, external);
  const std::vector<SourceSelect> schedule{{CommandSource::External, kId, kHandOver, "test"},
                                           {CommandSource::Expert, kId, kHandBack + 1, "test"}};
  const auto ref = h.run(request(5, kSteps, kId), schedule);
  ASSERT_EQ(ref.states.size(), states.size());
  for (std::size_t i = 0; i < states.size(); ++i) expect_bit_identical(states[i], ref.states[i]);
}

// The test flies as EXTERNAL and sends one non-finite and one out-of-range command: each is
// rejected, counted and logged, its step runs on the watchdog, and the episode goes on.
TEST_F(LockstepTest, NonFiniteAndOutOfRangeCommandsAreRejectedNeverApplied) {
  ServiceSet services({"physics", "expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 2));
  ASSERT_TRUE(client.physics_matched(dds::topics::kCommand, false, 2));
  ASSERT_TRUE(client.writers_matched());
  constexpr std::uint32_t kId = 909;
  EpisodeRequest req = request(6, 20, kId);
  req.source = CommandSource::External;
  ASSERT_TRUE(client.request(req));
  std::vector<VehicleState> states;
  while (auto s = client.next_state()) {
    if (s->episode_id != kId) continue;
    states.push_back(*s);
    if (s->terminal) break;
    VelocityCommand c{kId, s->step, CommandSource::External, {0.1, 0.0, 0.0}, 0.0};
    if (s->step == 5) c.v_W.y() = std::numeric_limits<double>::quiet_NaN();
    if (s->step == 9) c.v_W.z() = 5.0;  // beyond command_limits.v_max_mps
    client.command(c);
  }
  const auto done = client.finished(kId);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->outcome, EpisodeOutcome::Completed);
  EXPECT_EQ(done->rejected_commands, 2U);
  EXPECT_EQ(done->missed_deadlines, 0U) << "a rejection answers the step; nothing waits for the deadline";
  ASSERT_EQ(states.size(), 21U);
  for (std::uint32_t k = 1; k <= 20; ++k) {
    const bool rejected = k == 6 || k == 10;
    EXPECT_EQ(states[k].watchdog_active, rejected) << k;
    EXPECT_TRUE(states[k].body.p_W.allFinite()) << k;
    EXPECT_EQ(states[k].applied_v_W, rejected ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.1, 0, 0)) << k;
  }
  EXPECT_THAT(services.log("physics"), HasSubstr("rejected command from external for step 5: non-finite value"));
  EXPECT_THAT(services.log("physics"), HasSubstr("rejected command from external for step 9: out of range"));
}

// One command script through both drivers of the lockstep stepper: the physics node over DDS, with
// the test as the EXTERNAL source, and the in-process harness with the script as its provider.
// Stale, early, other-source and other-episode commands are ignored, an invalid one is rejected,
// two steps get no answer (missed deadlines, the watchdog's time growing): the same States bit for
// bit, the same counts. The 2 s deadline is the margin for the test's own answers on a loaded
// machine (a step takes well under 10 ms here); only the two unanswered steps wait it out.
TEST_F(LockstepTest, OneCommandScriptGivesTheSameEpisodeThroughTheNodeAndTheInProcessHarness) {
  physics_.lockstep.command_deadline_s = 2.0;
  ServiceSet services({"physics", "expert"}, {{"physics", "--set lockstep.command_deadline_s=2"}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 2));
  ASSERT_TRUE(client.physics_matched(dds::topics::kCommand, false, 2));
  ASSERT_TRUE(client.writers_matched());
  constexpr std::uint32_t kId = 5150, kSteps = 40;
  auto script = [](const VehicleState& s) {
    const std::uint32_t k = s.step;
    const VelocityCommand answer{s.episode_id, k, CommandSource::External, {0.2, 0.05 * std::sin(0.3 * k), 0.0}, 0.0};
    std::vector<VelocityCommand> out;
    if (k == 20 || k == 21) return out;  // no answer: the deadline passes
    VelocityCommand extra = answer;
    extra.v_W.x() = -0.3;
    switch (k % 5) {
      case 1: extra.step = k - 1; out.push_back(extra); break;                      // stale
      case 2: extra.step = k + 1; out.push_back(extra); break;                      // early
      case 3: extra.source = CommandSource::Snn; out.push_back(extra); break;       // another source
      case 4: extra.episode_id = s.episode_id + 1; out.push_back(extra); break;     // another episode
      default: break;
    }
    VelocityCommand a = answer;
    if (k == 10) a.v_W.y() = std::numeric_limits<double>::quiet_NaN();  // rejected
    out.push_back(a);
    return out;
  };
  EpisodeRequest req = request(8, kSteps, kId);
  req.source = CommandSource::External;
  ASSERT_TRUE(client.request(req));
  std::vector<VehicleState> states;
  while (auto s = client.next_state()) {
    if (s->episode_id != kId) continue;
    states.push_back(*s);
    if (s->terminal) break;
    for (const auto& c : script(*s)) client.command(c);
  }
  const auto done = client.finished(kId);
  ASSERT_TRUE(done);
  EXPECT_EQ(done->missed_deadlines, 2U);
  EXPECT_EQ(done->rejected_commands, 1U);

  harness::InProcessHarness h(world_, physics_, expert_);
  h.set_script(CommandSource::External, script);
  const auto ref = h.run(req);
  EXPECT_EQ(ref.status.missed_deadlines, 2U);
  EXPECT_EQ(ref.status.rejected_commands, 1U);
  EXPECT_EQ(ref.status.outcome, done->outcome);
  ASSERT_EQ(states.size(), ref.states.size());
  for (std::size_t i = 0; i < states.size(); ++i) expect_bit_identical(states[i], ref.states[i]);
  EXPECT_TRUE(states[11].watchdog_active && states[21].watchdog_active && states[22].watchdog_active);
}

TEST_F(LockstepTest, KillingTheExpertMidEpisodeEngagesTheWatchdogAndReportsMissedDeadlines) {
  // Capped at 250 steps/s so that the kill, sent when the test sees step 30, lands mid-episode
  // however late the test sees that State; the cap does not change the results.
  // source_lost_after_missed_steps=0: the episode runs to its end on the watchdog, so every
  // held step can be checked (the SOURCE_LOST ending has its own test).
  ServiceSet services({"physics", "expert"},
                      {{"physics", "--set lockstep.command_deadline_s=0.02 --set lockstep.max_steps_per_s=250 "
                                   "--set lockstep.source_lost_after_missed_steps=0"}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  auto client = std::make_unique<TestClient>(services.domain());
  ASSERT_TRUE(client->physics_matched(dds::topics::kState, true, 2));
  const pid_t expert_pid = services.pid("expert");
  const pid_t physics_pid = services.pid("physics");
  const auto expert_shm = testing::fastdds_shm_files_mapped_by(expert_pid);
  ASSERT_FALSE(expert_shm.empty());

  constexpr std::uint32_t kSteps = 300, kKillAt = 30;
  auto cli = std::async(std::launch::async, [&] {
    return services.cli("episode --steps 300 --seed 3 --episode-id 31337");
  });
  std::vector<VehicleState> states;
  while (auto s = client->next_state()) {
    if (s->episode_id != 31337) continue;
    states.push_back(*s);
    if (s->step == kKillAt && !s->terminal) {
      ASSERT_EQ(kill(expert_pid, SIGKILL), 0);
    }
    if (s->terminal) break;
  }
  const auto r = cli.get();
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const auto j = parse_line(r);
  EXPECT_EQ(j["status"], "completed") << "the watchdog holds the vehicle; the episode runs to the end";
  ASSERT_EQ(states.size(), kSteps + 1);
  // The last step the expert answered; State(k + 1) reports what drove step k.
  std::uint32_t last_answered = 0;
  for (std::uint32_t k = 1; k <= kSteps; ++k) {
    if (states[k].applied_source == CommandSource::Expert) last_answered = k - 1;
  }
  EXPECT_GE(last_answered + 1, kKillAt) << "the expert answered at least up to the step before the kill";
  EXPECT_LT(last_answered, kSteps - 50) << "the kill must take effect mid-episode";
  for (std::uint32_t k = last_answered + 2; k <= kSteps; ++k) {
    EXPECT_TRUE(states[k].watchdog_active) << k;
    EXPECT_EQ(states[k].applied_source, CommandSource::None) << k;
    EXPECT_EQ(states[k].applied_v_W, Eigen::Vector3d::Zero()) << k;
  }
  const int missed = j["missed_deadlines"].get<int>();
  EXPECT_GE(missed, static_cast<int>(kSteps - last_answered - 1));
  EXPECT_EQ(states.back().missed_deadlines, static_cast<std::uint32_t>(missed));
  EXPECT_TRUE(testing::alive(physics_pid)) << "physics keeps running";
  EXPECT_THAT(services.log("physics"), HasSubstr("watchdog"));
  // Discovery of a new participant is slow while the dead one's lease runs: allow for it.
  const auto st = services.cli("status --json --set connect_timeout_s=45", 90s);
  EXPECT_EQ(st.exit_code, 0) << st.err;
  EXPECT_THAT(st.out, HasSubstr("\"node\":\"physics\""));

  client.reset();  // it maps the killed expert's ports as a sender until it closes
  const auto down = services.down();
  EXPECT_EQ(down.exit_code, 0) << down.err;
  for (const auto& f : testing::existing_shm_files(expert_shm)) ADD_FAILURE() << "left in /dev/shm: " << f;
}

TEST_F(LockstepTest, RealtimeWatchdogLevelsAfterHalfASecondAndStopsTheMotorsAfterTwo) {
  ServiceSet services({"physics", "expert"}, {{"physics", "--set mode=realtime"}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 2));
  const pid_t expert_pid = services.pid("expert");
  constexpr std::uint32_t kKillAt = 25;  // 1 s into the episode
  const auto t0 = std::chrono::steady_clock::now();
  auto cli = std::async(std::launch::async, [&] {
    return services.cli("episode --steps 200 --seed 4 --episode-id 4444");
  });
  std::vector<VehicleState> states;
  while (auto s = client.next_state()) {
    if (s->episode_id != 4444) continue;
    states.push_back(*s);
    if (s->step == kKillAt && !s->terminal) kill(expert_pid, SIGKILL);
    if (s->terminal) break;
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto j = parse_line(cli.get());
  EXPECT_EQ(j["status"], "crashed") << "motors off after 2 s: the vehicle falls to the floor";
  EXPECT_THAT(j["reason"].get<std::string>(), HasSubstr("floor"));
  // Real time: physics holds the last command until 0.5 s of wall time have passed without one,
  // then levels (watchdog), and stops the motors at 2 s. Under load the kill lands later than the
  // step the test saw and steps can take longer than a period, so the stages are asserted as
  // transitions, not at step numbers counted from kKillAt: from the first watchdog step W on,
  // every step is the watchdog's; motors run from W until a step M, and are off from M on. A
  // step never runs faster than real time, so the 1.5 s from levelling to motors off is at most
  // 1.5 s worth of steps.
  const double period = physics_.control_period_s;
  std::size_t w = 0;
  while (w < states.size() && (states[w].step <= kKillAt || !states[w].watchdog_active)) ++w;
  ASSERT_LT(w, states.size()) << "the watchdog never engaged after the kill";
  std::size_t m = w;
  for (std::size_t k = w; k < states.size(); ++k) {
    if (states[k].terminal) break;
    EXPECT_TRUE(states[k].watchdog_active) << states[k].step;
    EXPECT_EQ(states[k].applied_source, CommandSource::None) << states[k].step;
    const bool off = *std::max_element(states[k].motor_pwm.begin(), states[k].motor_pwm.end()) == 0.0;
    if (m == w && off) m = k;
    if (m != w) {
      EXPECT_TRUE(off) << "motors stay off once stopped, step " << states[k].step;
    }
  }
  ASSERT_GT(m, w) << "the motors never stopped, or stopped the moment the vehicle levelled";
  EXPECT_LE(static_cast<double>(states[m].step - states[w].step), (2.0 - 0.5) / period + 2)
      << "levelled at step " << states[w].step << ", motors off at step " << states[m].step;
  EXPECT_TRUE(states.back().terminal);

  // Paced to the wall clock: the simulated span took about as long in real time.
  const double sim_s = states.back().sim_time_s;
  EXPECT_GT(wall_s, 0.9 * sim_s);
}

TEST_F(LockstepTest, SelectPrintsTheEpisodeAndStepAtWhichPhysicsAppliedTheSwitch) {
  ServiceSet services({"physics", "expert"}, {{"physics", "--set lockstep.max_steps_per_s=100"}});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  // Idle physics: the selection is latched for the next episode, and `select` says so.
  const auto idle = parse_line(services.cli("select expert"));
  EXPECT_EQ(idle["selected"], "expert");
  EXPECT_EQ(idle["episode_id"], 0);
  EXPECT_EQ(idle["effective_step"], -1);

  char tmpl[] = "/tmp/spikeservo-select-XXXXXX";
  const std::filesystem::path dir = mkdtemp(tmpl);
  {
    std::ofstream actions(dir / "actions.csv");
    actions << "vx,vy,vz\n";
    for (int k = 0; k < 1000; ++k) actions << "0.05,0,0\n";
  }
  // The CLI flies EXTERNAL from a script (10 s at 100 steps/s); the expert takes over mid-flight,
  // once the test has seen the episode under way.
  TestClient client(services.domain());
  auto flight = std::async(std::launch::async, [&] {
    return services.cli("episode --steps 1000 --seed 3 --episode-id 8181 --actions " + (dir / "actions.csv").string() +
                        " --record " + (dir / "record.jsonl").string());
  });
  while (auto s = client.next_state()) {
    if (s->episode_id == 8181 && s->step >= 20) break;
  }
  const auto sel = parse_line(services.cli("select expert"));
  const auto ep = parse_line(flight.get());
  EXPECT_EQ(ep["status"], "completed");
  ASSERT_EQ(sel["episode_id"], 8181) << sel.dump() << " (the episode was at step 20 or later, 10 s long)";
  EXPECT_EQ(sel["previous"], "external");
  const auto k = sel["effective_step"].get<std::int64_t>();
  std::ifstream record(dir / "record.jsonl");
  std::string line;
  int checked = 0;
  while (std::getline(record, line)) {
    const auto st = nlohmann::json::parse(line);
    if (st["terminal"].get<bool>()) continue;
    EXPECT_EQ(st["active_source"], st["step"].get<std::int64_t>() < k ? "external" : "expert")
        << "step " << st["step"] << ", switch reported at " << k;
    ++checked;
  }
  EXPECT_EQ(checked, 1000);
  std::filesystem::remove_all(dir);
}

// A foreign reader on episode_request (and a foreign writer on episode_status) satisfy every wait
// the CLI makes before its request, while no physics runs: the request is written, acknowledged
// by the foreigner, and lost to physics. The CLI writes it again until physics reports the
// episode; physics, started afterwards, flies it once.
TEST_F(LockstepTest, ARequestThatOnlyAForeignReaderAcknowledgedIsWrittenAgainUntilPhysicsStartsIt) {
  ServiceSet services({"expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  dds::Participant foreign(foreign_options(services.domain(), "foreign"));
  dds::Reader<wire::EpisodeRequestPubSubType> foreign_requests(foreign, "rt/spikeservo/episode_request", "request");
  dds::Writer<wire::EpisodeStatusPubSubType> foreign_status(foreign, "rt/spikeservo/episode_status", "events");
  auto flight = std::async(std::launch::async, [&] {
    return services.cli("episode --steps 50 --seed 6 --episode-id 7070 --set start_timeout_s=90");
  });
  dds::WaitSet ws;
  ws.attach(foreign_requests.data_condition());
  wire::EpisodeRequest seen;
  bool got = false;
  for (auto deadline = std::chrono::steady_clock::now() + 60s; !got && std::chrono::steady_clock::now() < deadline;) {
    ws.wait(100ms);
    while (foreign_requests.take(seen)) got = got || seen.episode_id() == 7070;
  }
  ASSERT_TRUE(got) << "the CLI never wrote its request";
  const auto up = services.up({"physics"});
  ASSERT_EQ(up.exit_code, 0) << up.err;
  const auto j = parse_line(flight.get());
  EXPECT_EQ(j["episode"], 7070);
  EXPECT_EQ(j["status"], "completed");
  EXPECT_EQ(j["steps"], 50);
  EXPECT_THAT(services.log("physics"), HasSubstr("episode 7070 started"));
  const std::string log = services.log("physics");
  std::size_t starts = 0;
  for (auto at = log.find("episode 7070 started"); at != std::string::npos; at = log.find("episode 7070 started", at + 1)) ++starts;
  EXPECT_EQ(starts, 1U) << "the repeats of a request physics started are ignored";
}

TEST_F(LockstepTest, AnEpisodeIdIsFlownOnceARepeatIsRefusedWithTheReason) {
  ServiceSet services({"physics", "expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kEpisodeRequest, false, 1)) << "physics reads the test's requests";
  ASSERT_TRUE(client.request(request(4, 20, 7171)));
  auto first = client.finished(7171, TestClient::kPatience);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->outcome, EpisodeOutcome::Completed);
  ASSERT_TRUE(client.request(request(4, 20, 7171)));  // the same id again, after it ran
  std::optional<EpisodeStatus> again;
  for (auto deadline = std::chrono::steady_clock::now() + TestClient::kPatience;
       !again && std::chrono::steady_clock::now() < deadline;) {
    auto s = client.finished(7171, 5s);
    if (s && s->outcome == EpisodeOutcome::Rejected) again = s;
  }
  ASSERT_TRUE(again) << "no REJECTED for the repeat";
  EXPECT_THAT(again->reason, HasSubstr("already ran"));
  // The CLI refuses such an id before it asks: physics's events history already has it.
  const auto cli = services.cli("episode --steps 20 --seed 4 --episode-id 7171");
  EXPECT_EQ(cli.exit_code, 2) << cli.out << cli.err;
  EXPECT_THAT(cli.err, HasSubstr("already used"));
}

// `status --wait` asks for the named nodes' participants, not for matched counts. Here physics's
// Command reader and State writer have each matched one foreign endpoint, and an "expert"
// NodeStatus claims those topics (and claims to have matched physics) from a participant physics
// never matched: counts say ready, the participants say no. Then the real expert makes it ready.
TEST_F(LockstepTest, StatusWaitIsNotFooledByForeignEndpointsStandingInForANamedNode) {
  ServiceSet services({"physics"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  dds::Participant foreign(foreign_options(services.domain(), "foreign"));
  dds::Writer<wire::CommandPubSubType> foreign_commands(foreign, dds::topics::kCommand);
  dds::Reader<wire::StatePubSubType> foreign_states(foreign, dds::topics::kState);
  struct Impostor {
    explicit Impostor(const dds::ParticipantOptions& o) : p(o), nodes(p, dds::topics::kNodeStatus), fake(p, dds::topics::kNodeStatus) {}
    dds::Participant p;
    dds::Reader<wire::NodeStatusPubSubType> nodes;
    dds::Writer<wire::NodeStatusPubSubType> fake;
  };
  auto impostor = std::make_unique<Impostor>(foreign_options(services.domain(), "impostor"));
  ASSERT_TRUE(foreign_commands.wait_for_matched(1, 30s));
  ASSERT_TRUE(foreign_states.wait_for_matched(1, 30s));

  // Physics's own report, once it shows the foreign endpoints matched.
  std::optional<NodeReport> physics;
  for (auto deadline = std::chrono::steady_clock::now() + 30s; std::chrono::steady_clock::now() < deadline;) {
    wire::NodeStatus m;
    while (impostor->nodes.take(m)) {
      if (m.node() != "physics") continue;
      NodeReport n = msgs::from_msg(m);
      const auto matched = [&](const std::string& topic) {
        return std::any_of(n.endpoints.begin(), n.endpoints.end(), [&](const EndpointReport& e) {
          return e.topic == topic && std::count(e.matched_participants.begin(), e.matched_participants.end(), foreign.id());
        });
      };
      if (matched("rt/spikeservo/command") && matched("rt/spikeservo/state")) physics = n;
    }
    if (physics) break;
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(physics) << "physics never reported matching the foreign endpoints";
  for (const auto& e : physics->endpoints) {
    if (e.topic != "rt/spikeservo/command" && e.topic != "rt/spikeservo/state") continue;
    EXPECT_EQ(std::count(e.matched_participants.begin(), e.matched_participants.end(), impostor->p.id()), 0)
        << e.topic << ": the impostor has no endpoints on these topics";
  }

  wire::NodeStatus fake;
  fake.node("expert");
  fake.pid(1);
  fake.host("impostor");
  fake.participant(impostor->p.id());
  fake.state(1);
  for (const auto& [topic, is_writer] : {std::pair{"rt/spikeservo/command", true}, std::pair{"rt/spikeservo/state", false}}) {
    wire::EndpointStatus e;
    e.topic(topic);
    e.is_writer(is_writer);
    e.matched(1);
    e.matched_participants().emplace_back(physics->participant);
    fake.endpoints().push_back(e);
  }
  ASSERT_TRUE(impostor->fake.write(fake));

  // Long enough for a new CLI participant to discover all three on a loaded machine.
  const auto fooled = services.cli("status --wait physics,expert --timeout 15");
  EXPECT_NE(fooled.exit_code, 0) << "ready with only foreign endpoints: " << fooled.out;
  EXPECT_THAT(fooled.err, HasSubstr("physics: reader rt/spikeservo/command has not matched expert"));
  EXPECT_THAT(fooled.err, HasSubstr("physics: writer rt/spikeservo/state has not matched expert"));

  // With the impostor gone (a real expert would refuse to start beside another "expert"), the
  // real one makes the set ready.
  impostor.reset();
  const auto up = services.up({"expert"});
  ASSERT_EQ(up.exit_code, 0) << up.err;
  const auto ready = services.cli("status --wait physics,expert --timeout 60");
  EXPECT_EQ(ready.exit_code, 0) << ready.out << ready.err;

  // `status --json` shows the participants the wait went by.
  const auto st = services.cli("status --json");
  ASSERT_EQ(st.exit_code, 0) << st.err;
  const auto nodes_json = nlohmann::json::parse(st.out);
  std::string expert_id;
  for (const auto& n : nodes_json) {
    if (n["node"] == "expert") expert_id = n["participant"];
  }
  ASSERT_EQ(expert_id.size(), 24U) << st.out;
  bool listed = false;
  for (const auto& n : nodes_json) {
    if (n["node"] != "physics") continue;
    EXPECT_EQ(n["participant"], physics->participant);
    for (const auto& e : n["endpoints"]) {
      if (e["topic"] != "rt/spikeservo/command") continue;
      for (const auto& id : e["matched_participants"]) listed = listed || id == expert_id;
    }
  }
  EXPECT_TRUE(listed) << "physics's Command reader lists the expert's participant: " << st.out;
}

TEST_F(LockstepTest, SigtermStopsEachServiceCleanlyAndFreesItsSharedMemory) {
  ServiceSet services({"physics", "expert"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  ASSERT_EQ(services.cli("episode --steps 50 --seed 2").exit_code, 0);
  // What each service owns (it holds the lock files of its own segments and listening ports);
  // segments of other participants it merely maps are theirs to release.
  std::set<std::string> owned;
  for (const std::string svc : {"expert", "physics"}) {
    auto mine = testing::fastdds_shm_files_owned_by(services.pid(svc));
    ASSERT_FALSE(mine.empty()) << svc;
    owned.merge(mine);
  }
  for (const std::string svc : {"expert", "physics"}) ASSERT_EQ(kill(services.pid(svc), SIGTERM), 0);
  for (const std::string svc : {"expert", "physics"}) {
    const pid_t pid = services.pid(svc);
    ASSERT_TRUE(testing::wait_gone(pid, 10s)) << svc << " did not exit on SIGTERM";
    EXPECT_THAT(services.log(svc), HasSubstr("shutting down")) << svc;
  }
  // Checked before deploy/down.sh runs its cleanup: the services released everything they own.
  for (const auto& f : testing::existing_shm_files(owned)) ADD_FAILURE() << "left /dev/shm/" << f;
}

TEST(CliTest, ExitsNonZeroWithAClearMessageWhenNothingAnswers) {
  testing::DomainLease lease;  // a domain nobody else uses
  const std::string env = "SPIKESERVO_DOMAIN=" + std::to_string(lease.id()) + " ";
  const std::string bin = (ServiceSet::build_dir() / "bin" / "spikeservo").string();
  const auto ep = testing::run_command(env + bin + " episode --seed 1 --set connect_timeout_s=0.5", 30s);
  EXPECT_EQ(ep.exit_code, 3);
  EXPECT_THAT(ep.err, HasSubstr("no physics service answered on DDS domain " + std::to_string(lease.id())));
  EXPECT_TRUE(ep.out.empty());
  const auto sel = testing::run_command(env + bin + " select snn --set connect_timeout_s=0.5", 30s);
  EXPECT_EQ(sel.exit_code, 3);
  const auto st = testing::run_command(env + bin + " status --set status_listen_s=0.3 --set connect_timeout_s=0.5", 30s);
  EXPECT_EQ(st.exit_code, 3);
  EXPECT_THAT(st.err, HasSubstr("no spikeservo services"));
  const auto bad = testing::run_command(env + bin + " episode --source warp", 30s);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.err, HasSubstr("--source"));
}

TEST(ServiceConfigTest, ABadConfigFileStopsTheServiceWithAClearMessage) {
  char tmpl[] = "/tmp/spikeservo-badcfg-XXXXXX";
  const std::string dir = mkdtemp(tmpl);
  const std::string file = dir + "/physics.yaml";
  testing::run_command("printf 'lockstep:\\n  command_deadline: 2\\n' > " + file);
  const std::string bin = (ServiceSet::build_dir() / "bin" / "spikeservo_physics").string();
  const auto r = testing::run_command(bin + " --config " + file, 30s);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(file + ":2: unknown key 'lockstep.command_deadline'"));
  const auto o = testing::run_command(bin + " --set vehicle.mass_kg=-1", 30s);
  EXPECT_EQ(o.exit_code, 2);
  EXPECT_THAT(o.err, HasSubstr("vehicle.mass_kg: must be in"));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace spikeservo
