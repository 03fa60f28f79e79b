// Multi-process lockstep throughput: the real physics and expert binaries (started by
// deploy/up.sh on a private DDS domain), driven episode by episode from this process.
#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/process_tuning.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/testing/keystore.hpp"
#include "spikeservo/testing/netns_hosts.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"

#include <benchmark/benchmark.h>
#include "spikeservo/common/benchmark_main.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/expert/pid_expert.hpp"

#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include <cstdio>
#include <sys/wait.h>
#include <csignal>
#include <regex>
#include <cstdlib>
#include <map>
#include <memory>
#include <optional>
#include <thread>
#include <utility>

namespace spikeservo {
namespace {

namespace wire = spikeservo::msg;
using namespace std::chrono_literals;

struct Rig {
  explicit Rig(const std::string& profile, std::vector<std::string> which = {"physics", "expert"})
      : services(services_with_profile(profile, std::move(which))),
        participant(options(services.domain(), profile)),
        requests(participant, dds::topics::kEpisodeRequest),
        status(participant, dds::topics::kEpisodeStatus, {}, dds::qos::kEvents) {
    if (!services.ok()) throw std::runtime_error("services did not start: " + services.up_result().err);
    requests.wait_for_matched(1, 10s);
    status.wait_for_matched(1, 10s);
  }
  // The profile reaches the services and up.sh's readiness check through the environment; a
  // secure profile also gets a keystore of its own, made once per process.
  static std::vector<std::string> services_with_profile(const std::string& profile, std::vector<std::string> which) {
    setenv("SPIKESERVO_DDS_PROFILE", profile.c_str(), 1);
    if (profile.find("secure") != std::string::npos) {
      static const testing::Keystore keystore;
      if (!keystore.ok()) throw std::runtime_error("make-certs.sh failed: " + keystore.result().err);
      setenv("SPIKESERVO_SECURITY_DIR", keystore.dir().c_str(), 1);
    }
    return which;
  }
  static dds::ParticipantOptions options(int domain, const std::string& profile) {
    dds::ParticipantOptions o;
    o.domain_id = domain;
    o.profile = profile;
    o.name = "spikeservo/bench";
    o.identity = "cli";  // requests episodes, as the operator does
    return o;
  }
  // Runs one episode; returns physics's own report of it.
  EpisodeStatus run(std::uint32_t id, std::uint32_t steps, CommandSource source = CommandSource::Expert) {
    requests.write(msgs::to_msg(seeded_request(id, id, steps, world.task, source)));
    wire::EpisodeStatus m;
    for (;;) {
      while (status.take(m)) {
        if (m.episode_id() == id && m.event() == 2) return *msgs::from_msg(m);
      }
      std::this_thread::sleep_for(1ms);
    }
  }
  WorldConfig world;
  testing::ServiceSet services;
  dds::Participant participant;
  dds::Writer<wire::EpisodeRequestPubSubType> requests;
  dds::Reader<wire::EpisodeStatusPubSubType> status;
};

// The benchmark loop of the expert-flown cases: one episode of state.range(0) steps an
// iteration. Returns the steps flown and physics's own wall time for them.
std::pair<std::int64_t, double> fly_expert_episodes(benchmark::State& state, Rig& rig) {
  const auto steps = static_cast<std::uint32_t>(state.range(0));
  std::uint32_t id = 1;
  double physics_wall_s = 0.0;
  std::int64_t total = 0;
  for (auto _ : state) {
    const EpisodeStatus s = rig.run(id++, steps);
    total += s.steps_completed;
    physics_wall_s += s.wall_time_s;
    if (s.missed_deadlines != 0) state.SkipWithError("missed deadlines in a benchmark episode");
  }
  return {total, physics_wall_s};
}

void BM_MultiProcessLockstep(benchmark::State& state, const std::string& profile) {
  Rig rig(profile);
  const auto [total, physics_wall_s] = fly_expert_episodes(state, rig);
  state.SetItemsProcessed(total);
  state.counters["control_steps_per_s"] = benchmark::Counter(static_cast<double>(total), benchmark::Counter::kIsRate);
  // Physics's own clock, excluding request/status round trips: the lockstep loop itself.
  state.counters["loop_steps_per_s"] = static_cast<double>(total) / physics_wall_s;
  state.counters["x_real_time"] = static_cast<double>(total) * 0.04 / physics_wall_s;
}
// The viewer's cost to the lockstep (physics, expert and the camera, whose images the viewer
// sends): no viewer (mode 0), the viewer with no client (1), the viewer with Foxglove's own
// client subscribed to every channel (2), the same with the writers' throttle off, every
// sample delivered to the viewer (3), and mode 2 with the viewer at the services' priority
// (niceness 0 instead of the shipped 10) (4); each on services of its own in this one run.
void BM_MultiProcessLockstepViewer(benchmark::State& state) {
  const auto mode = state.range(1);
  std::vector<std::string> which{"physics", "expert", "camera"};
  if (mode > 0) which.emplace_back("viewer");
  const char* viewer_args = mode == 3 ? "--set port=0 --set throttle_at_source=false"
                            : mode == 4 ? "--set port=0 --set niceness=0"
                                        : "--set port=0";
  setenv("SPIKESERVO_ARGS_VIEWER", viewer_args, 1);
  Rig rig("spikeservo_local", which);
  pid_t client = -1;
  const std::string ready = "/tmp/spikeservo-viewer-bench-" + std::to_string(getpid());
  std::remove(ready.c_str());
  if (mode >= 2) {
    const std::regex re(R"(ws://127\.0\.0\.1:(\d+))");
    std::smatch m;
    std::string log;
    for (int i = 0; i < 100 && !std::regex_search(log = rig.services.log("viewer"), m, re); ++i) {
      std::this_thread::sleep_for(100ms);
    }
    if (m.empty()) {
      state.SkipWithError("the viewer did not report its port");
      return;
    }
    const std::string cmd = "exec node " +
                            (testing::ServiceSet::source_dir() / "tests" / "viewer_client" / "subscribe_all.mjs").string() +
                            " --url ws://127.0.0.1:" + m[1].str() + " --ready " + ready + " >/dev/null 2>&1";
    client = fork();
    if (client == 0) {
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    for (int i = 0; i < 300 && access(ready.c_str(), F_OK) != 0; ++i) std::this_thread::sleep_for(100ms);
    if (access(ready.c_str(), F_OK) != 0) {
      kill(client, SIGKILL);
      waitpid(client, nullptr, 0);
      state.SkipWithError("the Foxglove client did not subscribe (is tests/viewer_client installed?)");
      return;
    }
    std::this_thread::sleep_for(1s);  // the channels advertised after the first batch
  }
  const auto [total, physics_wall_s] = fly_expert_episodes(state, rig);
  if (client > 0) {
    kill(client, SIGTERM);
    waitpid(client, nullptr, 0);
    std::remove(ready.c_str());
  }
  state.counters["loop_steps_per_s"] = static_cast<double>(total) / physics_wall_s;
}

// The camera in the loop, as the SNN will fly: State(k) -> camera -> Features(k) -> a command
// source -> Command(k) -> physics. This process is that source: it answers each State only once
// the camera's Features for it arrived (with the expert's law, so the flight stays sane).
void BM_MultiProcessLockstepCameraInLoop(benchmark::State& state) {
  Rig rig("spikeservo_local", {"physics", "camera"});
  const expert::ExpertConfig expert_cfg;
  expert::PidExpert expert(expert_cfg, rig.world.task.target_W);
  dds::Reader<wire::StatePubSubType> states(rig.participant, dds::topics::kState, {}, dds::qos::kStream);
  dds::Reader<wire::FeaturesPubSubType> features(rig.participant, dds::topics::kFeatures, {}, dds::qos::kStream);
  dds::Writer<wire::CommandPubSubType> commands(rig.participant, dds::topics::kCommand);
  states.wait_for_matched(1, 10s);
  features.wait_for_matched(1, 10s);
  commands.wait_for_matched(1, 10s);
  std::this_thread::sleep_for(500ms);  // let physics and the camera match us back
  dds::WaitSet ws;
  ws.attach(states.data_condition()).attach(features.data_condition()).attach(rig.status.data_condition());
  const auto steps = static_cast<std::uint32_t>(state.range(0));
  std::uint32_t id = 1000;
  std::int64_t total = 0;
  for (auto _ : state) {
    rig.requests.write(msgs::to_msg(seeded_request(id, id, steps, rig.world.task, CommandSource::External)));
    std::optional<VehicleState> pending;
    std::int64_t features_step = -1;
    bool done = false;
    while (!done) {
      ws.wait(1s);
      wire::State sm;
      while (states.take(sm)) {
        if (sm.episode_id() == id && !sm.terminal()) pending = msgs::from_msg(sm);
      }
      wire::Features fm;
      while (features.take(fm)) {
        if (fm.episode_id() == id) features_step = fm.step();
      }
      if (pending && features_step == static_cast<std::int64_t>(pending->step)) {
        VelocityCommand c = expert.command(*pending);
        c.source = CommandSource::External;
        commands.write(msgs::to_msg(c));
        pending.reset();
      }
      wire::EpisodeStatus m;
      while (rig.status.take(m)) {
        if (m.episode_id() == id && m.event() == 2) {
          done = true;
          total += m.steps_completed();
          if (m.missed_deadlines() != 0) state.SkipWithError("missed deadlines with the camera in the loop");
        }
      }
    }
    ++id;
  }
  state.counters["control_steps_per_s"] = benchmark::Counter(static_cast<double>(total), benchmark::Counter::kIsRate);
  state.counters["x_real_time"] = benchmark::Counter(static_cast<double>(total) * 0.04, benchmark::Counter::kIsRate);
}
// Across network-namespace hosts (root only; deploy/netns.sh): physics on h1, the expert on h2,
// each episode requested by the operator CLI on h3. The unsecured multi-host profile (discovery
// server on h1) against the secure one (unicast peers, DDS-Security), in the same run. Each
// iteration starts a CLI process, whose discovery is not part of the lockstep, so the time is
// physics's own loop time (its EpisodeStatus.wall_time_s, reported as manual time).
void BM_MultiProcessLockstepAcrossHosts(benchmark::State& state, const std::string& profile) {
  if (geteuid() != 0) {
    state.SkipWithError("network namespaces need root");
    return;
  }
  const testing::NetnsHosts hosts(3);
  if (hosts.up_result().exit_code != 0) {
    state.SkipWithError(("deploy/netns.sh up failed: " + hosts.up_result().err).c_str());
    return;
  }
  std::map<std::string, std::string> env = {{"SPIKESERVO_DDS_PROFILE", profile},
                                            {"SPIKESERVO_PLACE_PHYSICS", hosts.ns("h1")},
                                            {"SPIKESERVO_PLACE_EXPERT", hosts.ns("h2")},
                                            {"SPIKESERVO_PLACE_CLI", hosts.ns("h3")}};
  if (profile == "spikeservo_discovery_client") {
    env["SPIKESERVO_DISCOVERY_SERVER"] = testing::NetnsHosts::address(1) + ":11811";
    env["SPIKESERVO_PLACE_DISCOVERY"] = hosts.ns("h1");
  } else {
    static const testing::Keystore keystore;
    if (!keystore.ok()) throw std::runtime_error("make-certs.sh failed: " + keystore.result().err);
    env["SPIKESERVO_SECURITY_DIR"] = keystore.dir().string();
    env["SPIKESERVO_PEERS"] = testing::NetnsHosts::address(1) + "," + testing::NetnsHosts::address(2) + "," +
                              testing::NetnsHosts::address(3);
  }
  const testing::ServiceSet services({"physics", "expert"}, {}, env);
  if (!services.ok()) {
    state.SkipWithError(("services did not start: " + services.up_result().err).c_str());
    return;
  }
  const auto steps = state.range(0);
  std::int64_t total = 0;
  std::uint32_t seed = 1;
  for (auto _ : state) {
    const auto r = testing::run_command(services.env_prefix() + " " + hosts.on("h3") + testing::bin_path("spikeservo") +
                                        " episode --source expert --steps " + std::to_string(steps) + " --seed " +
                                        std::to_string(seed++) + " --set connect_timeout_s=30");
    const auto j = nlohmann::json::parse(r.out, nullptr, false);
    if (r.exit_code != 0 || j.is_discarded() || j["missed_deadlines"] != 0) {
      state.SkipWithError(("episode failed: " + r.out + r.err).c_str());
      break;
    }
    state.SetIterationTime(j["wall_time_s"].get<double>());
    total += j["steps"].get<std::int64_t>();
  }
  state.counters["control_steps_per_s"] = benchmark::Counter(static_cast<double>(total), benchmark::Counter::kIsRate);
  state.counters["x_real_time"] = benchmark::Counter(static_cast<double>(total) * 0.04, benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_MultiProcessLockstepAcrossHosts, discovery_client, std::string("spikeservo_discovery_client"))
    ->Arg(2000)->UseManualTime()->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK_CAPTURE(BM_MultiProcessLockstepAcrossHosts, secure_peers, std::string("spikeservo_secure_peers"))
    ->Arg(2000)->UseManualTime()->Unit(benchmark::kMillisecond)->MinTime(3.0);

BENCHMARK(BM_MultiProcessLockstepViewer)
    ->ArgNames({"steps", "viewer"})
    ->Args({2000, 0})->Args({2000, 1})->Args({2000, 2})->Args({2000, 3})->Args({2000, 4})
    ->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(5.0);

BENCHMARK(BM_MultiProcessLockstepCameraInLoop)->Arg(600)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(5.0);

BENCHMARK_CAPTURE(BM_MultiProcessLockstep, shm, std::string("spikeservo_local"))
    ->Arg(2000)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK_CAPTURE(BM_MultiProcessLockstep, secure_shm, std::string("spikeservo_secure"))
    ->Arg(2000)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK_CAPTURE(BM_MultiProcessLockstep, udp_loopback, std::string("spikeservo_loopback_udp"))
    ->Arg(2000)->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace
}  // namespace spikeservo

SPIKESERVO_BENCHMARK_MAIN()
