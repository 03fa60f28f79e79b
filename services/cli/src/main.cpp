// spikeservo: the operator CLI. Talks to the running services over DDS (or runs the in-process
// harness with --in-process). Exit codes: 0 success, 1 episode ended other than completed,
// 2 bad usage or config, 3 nothing answered in time.

#include "spikeservo/common/duration.hpp"
#include "spikeservo/common/episode_ids.hpp"
#include "spikeservo/common/worker_namespace.hpp"
#include "spikeservo/cli/cli_config.hpp"
#include "spikeservo/cli/cli_core.hpp"
#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/logging.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/common/service_options.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_directory.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "node/camera_image_frame.hpp"
#include "node/eval_runner.hpp"
#include "spikeservo/expert/expert_config.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/harness/in_process_evaluation.hpp"
#include "spikeservo/harness/in_process_training.hpp"
#include "spikeservo/dds/shutdown_signal.hpp"
#include "spikeservo/common/domain_json.hpp"
#include "spikeservo/common/episode_progress.hpp"
#include "spikeservo/dds/source_selector.hpp"
#include "spikeservo/snn_learner/training_progress.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/physics/physics_config.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"
#include "spikeservo/snn_inference/snn_inference_config.hpp"

#include <spdlog/spdlog.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spikeservo/msg/CameraImagePubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>
#include <spikeservo/msg/SourceSelectPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <memory>
#include <optional>
#include <cstdio>
#include <fmt/format.h>
#include <iostream>
#include <limits>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace spikeservo::cli {
namespace {

namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

constexpr int kExitCompleted = 0;
constexpr int kExitNotCompleted = 1;
constexpr int kExitNoAnswer = 3;

std::chrono::milliseconds ms(double seconds) { return seconds_to_ms(seconds); }

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

int no_answer(const std::string& what) {
  std::fprintf(stderr, "spikeservo: %s\n", what.c_str());
  return kExitNoAnswer;
}

struct EpisodeArgs {
  std::uint64_t seed = 0;
  std::uint32_t steps = 600;
  std::string source = "expert";
  std::uint32_t episode_id = 0;
  std::vector<double> pose;  // x y z, overrides the seeded sample
  double timeout_s = 0.0;    // 0 = wait as long as physics is alive
  bool in_process = false;
  std::filesystem::path physics_config;
  std::filesystem::path expert_config;
  std::filesystem::path actions_file;  // --actions: this CLI is the EXTERNAL source, row k answering State(k)
  std::filesystem::path record_file;   // --record: every State as a JSON line
};

// What --actions and --record make of an episode, over DDS and in process alike.
struct EpisodeScript {
  std::vector<Eigen::Vector3d> actions;  // empty: no --actions
  std::unique_ptr<std::ofstream> record;

  static EpisodeScript open(const EpisodeArgs& a, std::uint32_t steps) {
    EpisodeScript s;
    if (!a.actions_file.empty()) s.actions = read_action_script(a.actions_file, steps);
    if (!a.record_file.empty()) {
      s.record = std::make_unique<std::ofstream>(a.record_file);
      if (!*s.record) throw std::runtime_error(fmt::format("{}: cannot write the record", a.record_file.string()));
    }
    return s;
  }
  [[nodiscard]] std::optional<VelocityCommand> answer(const VehicleState& st) const {
    if (actions.empty() || st.terminal || st.step >= actions.size()) return std::nullopt;
    return VelocityCommand{st.episode_id, st.step, CommandSource::External, actions[st.step], 0.0};
  }
  void add(const VehicleState& st) {
    if (record) *record << state_json(st).dump() << '\n';
  }
  void close(const std::filesystem::path& file) {
    if (!record) return;
    record->close();
    if (!*record) throw std::runtime_error(fmt::format("{}: writing the record failed", file.string()));
  }
};

EpisodeRequest make_request(const EpisodeArgs& a, const WorldConfig& world) {
  const auto source = parse_command_source(a.actions_file.empty() ? a.source : "external");
  if (!source) throw std::invalid_argument("--source must be expert, snn, external or none");
  EpisodeRequest r = seeded_request(0, a.seed, a.steps, world.task, *source);
  if (!a.pose.empty()) {
    if (a.pose.size() != 3) throw std::invalid_argument("--pose takes three numbers: x y z");
    r.pose.p_W = {a.pose[0], a.pose[1], a.pose[2]};
  }
  r.episode_id = a.episode_id != 0 ? a.episode_id : episode_id_base();
  return r;
}

int episode_in_process(const EpisodeArgs& a, const EpisodeRequest& r, const WorldConfig& world) {
  const auto physics = config::load_file<physics::PhysicsConfig>(a.physics_config);
  const auto expert = config::load_file<expert::ExpertConfig>(a.expert_config);
  EpisodeScript script = EpisodeScript::open(a, r.num_steps);
  harness::InProcessHarness h(world, physics, expert);
  if (!script.actions.empty()) {
    h.set_script(CommandSource::External, [&](const VehicleState& st) {
      std::vector<VelocityCommand> out;
      if (auto c = script.answer(st)) out.push_back(*c);
      return out;
    });
  }
  const auto t0 = Clock::now();
  auto rec = h.run(r, {}, /*record=*/script.record != nullptr);
  rec.status.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  for (const VehicleState& st : rec.states) script.add(st);
  script.close(a.record_file);
  std::cout << episode_summary({r, rec.status, world.task.target_W, "in-process"}).dump() << std::endl;
  return rec.status.outcome == EpisodeOutcome::Completed ? kExitCompleted : kExitNotCompleted;
}

int episode_over_dds(const EpisodeArgs& a, const EpisodeRequest& r, const WorldConfig& world, const CliConfig& cfg,
                     dds::NodeRuntime& rt) {
  EpisodeScript script = EpisodeScript::open(a, r.num_steps);
  dds::Participant p(rt.participant);
  dds::Writer<wire::EpisodeRequestPubSubType> request_writer(p, dds::topics::kEpisodeRequest, rt.ns);
  dds::Reader<wire::EpisodeStatusPubSubType> status_reader(p, dds::topics::kEpisodeStatus, rt.ns, dds::qos::kEvents);
  // With --actions this CLI is a lockstep source (as the expert: every State answered); with
  // --record it reads every State.
  std::optional<dds::Reader<wire::StatePubSubType>> state_reader;
  std::optional<dds::Writer<wire::CommandPubSubType>> command_writer;
  if (script.record || !script.actions.empty()) state_reader.emplace(p, dds::topics::kState, rt.ns, dds::qos::kLockstep);
  if (!script.actions.empty()) command_writer.emplace(p, dds::topics::kCommand, rt.ns);
  const int domain = rt.participant.domain_id;
  if (!request_writer.wait_for_matched(1, ms(cfg.connect_timeout_s)) ||
      !status_reader.wait_for_matched(1, ms(cfg.connect_timeout_s)) ||
      (state_reader && !state_reader->wait_for_matched(1, ms(cfg.connect_timeout_s))) ||
      (command_writer && !command_writer->wait_for_matched(1, ms(cfg.connect_timeout_s)))) {
    return no_answer(fmt::format("no physics service answered on DDS domain {} within {:.1f} s "
                                 "(start the services with deploy/up.sh, or check SPIKESERVO_DOMAIN)",
                                 domain, cfg.connect_timeout_s));
  }
  // An id already in physics's recent events was used before: its old STARTED and FINISHED would
  // be taken for this episode's, and physics refuses a repeat anyway. The history arrives just
  // after the match (the writer's next heartbeat, 50 ms); a physics with none costs this wait.
  {
    dds::WaitSet history;
    history.attach(status_reader.data_condition());
    history.wait(400ms);
    wire::EpisodeStatus old;
    while (status_reader.take(old)) {
      if (old.episode_id() == r.episode_id) {
        throw std::invalid_argument(fmt::format("episode id {} was already used on this physics; pick a new --episode-id",
                                                r.episode_id));
      }
    }
  }
  request_writer.write(msgs::to_msg(r));
  if (!request_writer.wait_for_acknowledgments(ms(cfg.ack_timeout_s))) {
    return no_answer(fmt::format("physics did not acknowledge episode {} within {:.1f} s", r.episode_id, cfg.ack_timeout_s));
  }
  dds::WaitSet ws;
  ws.attach(status_reader.data_condition()).attach(rt.shutdown->guard());
  if (state_reader) ws.attach(state_reader->data_condition());
  const auto t0 = Clock::now();
  // The request again until physics reports it (a foreign reader may have been the one that
  // matched and acknowledged it); only the rule for that, EpisodeProgress's, is used here.
  EpisodeProgress progress;
  progress.begin(r.episode_id, t0, {ms(cfg.start_timeout_s), std::chrono::hours(24 * 365), {}});
  bool started = false;
  bool terminal_seen = !state_reader;  // the record ends with the terminal State
  std::optional<EpisodeStatus> finished;
  Clock::time_point finished_at;
  wire::EpisodeStatus m;
  wire::State state_msg;
  for (;;) {
    ws.wait(250ms);
    while (state_reader && state_reader->take(state_msg)) {
      if (state_msg.episode_id() != r.episode_id) continue;
      const auto st = msgs::from_msg(state_msg);
      if (!st) continue;
      script.add(*st);
      terminal_seen = terminal_seen || st->terminal;
      if (auto c = script.answer(*st)) command_writer->write(msgs::to_msg(*c));
    }
    while (status_reader.take(m)) {  // drained even once finished: unread, they would keep waking the wait
      if (finished || m.episode_id() != r.episode_id) continue;
      const auto s = msgs::from_msg(m);
      if (!s) continue;
      progress.on_status(*s, Clock::now());
      if (s->event == EpisodeEvent::Started) {
        started = true;
        spdlog::debug("episode {} started", r.episode_id);
        continue;
      }
      finished = *s;  // printed once the terminal State is recorded too
      finished_at = Clock::now();
      if (s->outcome == EpisodeOutcome::Rejected) terminal_seen = true;  // it never flew: no States come
    }
    if (progress.resend_due(Clock::now())) request_writer.write(msgs::to_msg(r));
    if (finished && !terminal_seen && Clock::now() - finished_at > 5s) {
      std::fprintf(stderr, "spikeservo: the terminal State of episode %u did not arrive; the record ends before it\n",
                   r.episode_id);
      terminal_seen = true;
    }
    if (finished && terminal_seen) {
      script.close(a.record_file);
      std::cout << episode_summary({r, *finished, world.task.target_W, "dds"}).dump() << std::endl;
      return finished->outcome == EpisodeOutcome::Completed ? kExitCompleted : kExitNotCompleted;
    }
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    if (rt.shutdown->requested()) {
      return no_answer(fmt::format("interrupted; episode {} keeps running on physics", r.episode_id));
    }
    if (!started && elapsed > cfg.start_timeout_s) {
      return no_answer(fmt::format("physics did not start episode {} within {:.1f} s", r.episode_id, cfg.start_timeout_s));
    }
    if (request_writer.matched_count() == 0) return no_answer("physics went away during the episode");
    if (a.timeout_s > 0.0 && elapsed > a.timeout_s) {
      return no_answer(fmt::format("episode {} did not finish within {:.1f} s", r.episode_id, a.timeout_s));
    }
  }
}

struct SelectArgs {
  std::string source;
  std::int64_t at_step = SourceSelect::kNextStep;
  std::uint32_t episode_id = 0;
};

int select_source(const SelectArgs& a, const CliConfig& cfg, dds::NodeRuntime& rt) {
  const auto source = parse_command_source(a.source);
  if (!source || *source == CommandSource::None) throw std::invalid_argument("select takes expert, snn or external");
  if (a.at_step < SourceSelect::kNextStep) throw std::invalid_argument("--at-step must be >= 0");
  dds::Participant p(rt.participant);
  dds::SourceSelector selector(p, rt.ns);
  if (!selector.wait_for_physics(ms(cfg.connect_timeout_s))) {
    return no_answer(fmt::format("no physics service answered on DDS domain {} within {:.1f} s",
                                 rt.participant.domain_id, cfg.connect_timeout_s));
  }
  const SourceSelect sel{*source, a.episode_id, a.at_step, dds::SourceSelector::unique_tag("cli")};
  if (!selector.send(sel)) return no_answer("the selection could not be written");
  nlohmann::ordered_json j;
  j["selected"] = std::string(to_string(*source));
  if (a.at_step != SourceSelect::kNextStep) {
    if (!selector.wait_delivered(ms(cfg.ack_timeout_s))) {
      return no_answer(fmt::format("physics did not acknowledge the selection within {:.1f} s", cfg.ack_timeout_s));
    }
    // Scheduled: physics applies it when that step comes, possibly in an episode not yet started.
    j["scheduled_step"] = a.at_step;
    j["episode_id"] = a.episode_id;
    std::cout << j.dump() << std::endl;
    return 0;
  }
  const auto sw = selector.wait_for_switch(sel.requested_by, ms(cfg.ack_timeout_s), rt.shutdown.get());
  if (!sw) return no_answer(fmt::format("physics did not report applying the selection within {:.1f} s", cfg.ack_timeout_s));
  j["previous"] = std::string(to_string(sw->previous_source));
  // -1 with episode 0: physics was between episodes; the next episode that names no source starts with it.
  j["effective_step"] = sw->effective_step;
  j["episode_id"] = sw->episode_id;
  std::cout << j.dump() << std::endl;
  return 0;
}

// The model snn_inference runs, as the commands that check a weights file against it see it:
// its config file plus the same --set overrides it was started with.
struct InferenceModelArgs {
  std::filesystem::path config = config_dir() / "snn_inference.yaml";
  std::vector<std::string> overrides;

  void add_to(CLI::App* cmd) {
    cmd->add_option("--inference-config", config, "snn_inference config whose model the file must fit")
        ->capture_default_str();
    cmd->add_option("--inference-set", overrides,
                    "override a key of that config, as snn_inference was started (--set model.output_decay=0)");
  }
  [[nodiscard]] snn_inference::SnnInferenceConfig load() const {
    return config::load_file<snn_inference::SnnInferenceConfig>(config, overrides);
  }
};

struct WeightsPublishArgs {
  std::filesystem::path file;
  std::uint32_t version = 1;
  std::string note;  // default: the file name
  InferenceModelArgs inference;
};

// Loads and checks a weights file against the model snn_inference expects. Before any DDS entity:
// a bad file is one line on stderr and exit 2, and nothing is published.
SnnWeightsUpdate weights_packet(const WeightsPublishArgs& a) {
  const auto inference = a.inference.load();
  snn::SnnWeights w;
  try {
    w = snn::load_weights(a.file, &inference.model);
  } catch (const snn::CheckpointError& e) {
    throw std::invalid_argument(e.what());  // starts with the file name
  }
  // Re-encoded from what was checked: the blob carries the model metadata, whatever wrote the file.
  return snn::make_weights_packet(snn::encode_weights(w.model, w.params), a.version, 0,
                                  a.note.empty() ? a.file.filename().string() : a.note);
}

// Publishes weights on the latched SnnWeights topic and waits until every matched reader (the
// inference service) acknowledged them. The sample lives as long as this process: a reader that
// starts later does not get it.
int weights_publish(const SnnWeightsUpdate& packet, const CliConfig& cfg, dds::NodeRuntime& rt) {
  dds::Participant p(rt.participant);
  dds::Writer<wire::SnnWeightsPubSubType> writer(p, dds::topics::kSnnWeights);
  if (!writer.wait_for_matched(1, ms(cfg.connect_timeout_s))) {
    return no_answer(fmt::format("no snn_inference service answered on DDS domain {} within {:.1f} s "
                                 "(nothing published)",
                                 rt.participant.domain_id, cfg.connect_timeout_s));
  }
  writer.write(msgs::to_msg(packet));
  if (!writer.wait_for_acknowledgments(ms(cfg.ack_timeout_s))) {
    return no_answer(fmt::format("SnnWeights version {} was not acknowledged within {:.1f} s", packet.version,
                                 cfg.ack_timeout_s));
  }
  nlohmann::ordered_json j;
  j["published"] = true;
  j["version"] = packet.version;
  j["bytes"] = packet.blob.size();
  j["crc32"] = fmt::format("{:08x}", packet.crc32);
  j["readers"] = writer.matched_count();
  std::cout << j.dump() << std::endl;
  return 0;
}

// The figures are drawn by deploy/report/report.py with Debian's matplotlib (/usr/bin/python3,
// not whatever python3 comes first on PATH: that one may lack python3-matplotlib).
int report(const std::filesystem::path& dir, const std::filesystem::path& train_log) {
  const auto script = source_dir() / "deploy" / "report" / "report.py";
  std::string cmd = "/usr/bin/python3 " + shell_quote(script.string()) + " " + shell_quote(dir.string());
  if (!train_log.empty()) cmd += " --train-log " + shell_quote(train_log.string());
  const int rc = std::system(cmd.c_str());
  if (rc == -1) throw std::runtime_error("cannot run /usr/bin/python3");
  return WIFEXITED(rc) && WEXITSTATUS(rc) == 0 ? 0 : 2;
}

struct StatusArgs {
  std::vector<std::string> wait_for;
  double timeout_s = 20.0;
  bool json = false;
  bool quiet = false;
};

void print_status(const std::map<std::string, NodeReport>& nodes, const std::optional<EpisodeStatus>& last, bool json) {
  if (json) {
    nlohmann::ordered_json j = nlohmann::ordered_json::array();
    for (const auto& [name, n] : nodes) {
      nlohmann::ordered_json e = nlohmann::ordered_json::array();
      for (const auto& ep : n.endpoints) {
        e.push_back({{"topic", ep.topic},
                     {"writer", ep.is_writer},
                     {"matched", ep.matched},
                     {"matched_participants", ep.matched_participants}});
      }
      j.push_back({{"node", name}, {"namespace", std::string(namespace_of(name))}, {"pid", n.pid}, {"host", n.host},
                   {"participant", n.participant}, {"state", std::string(node_state_name(n.state))},
                   {"episode", n.episode_id}, {"step", n.step}, {"uptime_s", n.uptime_s}, {"detail", n.detail},
                   {"endpoints", e}});
    }
    std::cout << j.dump() << std::endl;
    return;
  }
  std::printf("%-20s %-8s %-14s %-9s %-10s %-6s %-9s %s\n", "NODE", "PID", "HOST", "STATE", "EPISODE", "STEP", "UPTIME",
              "DETAIL");
  for (const auto& [name, n] : nodes) {
    std::printf("%-20s %-8u %-14s %-9s %-10u %-6u %-9s %s\n", name.c_str(), n.pid, n.host.c_str(),
                std::string(node_state_name(n.state)).c_str(), n.episode_id, n.step,
                fmt::format("{:.1f}s", n.uptime_s).c_str(), n.detail.c_str());
  }
  std::vector<NodeReport> seen;
  for (const auto& [name, n] : nodes) seen.push_back(n);
  for (const std::string& line : worker_lines(seen)) std::printf("%s\n", line.c_str());
  if (last) {
    std::printf("last episode: %u %s (%s), %u steps\n", last->episode_id, std::string(to_string(last->outcome)).c_str(),
                last->reason.c_str(), last->steps_completed);
  }
}

int status(const StatusArgs& a, const CliConfig& cfg, dds::NodeRuntime& rt) {
  dds::Participant p(rt.participant);
  dds::NodeDirectory directory(p);
  dds::Reader<wire::EpisodeStatusPubSubType> episodes_reader(p, dds::topics::kEpisodeStatus, rt.ns, dds::qos::kEvents);
  dds::WaitSet ws;
  ws.attach(directory.data_condition()).attach(rt.shutdown->guard());
  const std::map<std::string, NodeReport>& nodes = directory.nodes();
  std::optional<EpisodeStatus> last;
  const bool waiting = !a.wait_for.empty();
  const auto start = Clock::now();
  // Without --wait: listen status_listen_s, or up to connect_timeout_s while nothing has answered
  // (discovery of a new participant can take a couple of seconds on a loaded machine).
  const auto listen_until = start + ms(cfg.status_listen_s);
  const auto give_up = start + ms(waiting ? a.timeout_s : std::max(cfg.status_listen_s, cfg.connect_timeout_s));
  std::vector<std::string> missing;
  while (!rt.shutdown->requested()) {
    ws.wait(100ms);
    directory.update();
    wire::EpisodeStatus e;
    while (episodes_reader.take(e)) {
      if (auto s = msgs::from_msg(e); s && s->event == EpisodeEvent::Finished) last = s;
    }
    if (waiting) {
      std::vector<NodeReport> seen;
      for (const auto& [_, n] : nodes) seen.push_back(n);
      missing = missing_wiring(seen, a.wait_for);
      if (missing.empty()) break;
    }
    const auto now = Clock::now();
    if (now >= give_up || (!waiting && !nodes.empty() && now >= listen_until)) break;
  }
  if (waiting && !missing.empty()) {
    std::string msg = fmt::format("services not connected on DDS domain {} after {:.1f} s:", rt.participant.domain_id,
                                  a.timeout_s);
    for (const auto& line : missing) msg += "\n  " + line;
    return no_answer(msg);
  }
  if (nodes.empty()) return no_answer(fmt::format("no spikeservo services on DDS domain {}", rt.participant.domain_id));
  if (!a.quiet) print_status(nodes, last, a.json);
  return 0;
}

struct SnapshotArgs {
  std::filesystem::path out = "snapshot.png";
};

// The newest camera frame, with the detection drawn, written as an image file.
int snapshot(const SnapshotArgs& a, const CliConfig& cfg, dds::NodeRuntime& rt) {
  dds::Participant p(rt.participant);
  dds::Reader<wire::CameraImagePubSubType> reader(p, dds::topics::kCameraImage, rt.ns, dds::qos::kLatched);
  dds::WaitSet ws;
  ws.attach(reader.data_condition()).attach(rt.shutdown->guard());
  wire::CameraImage m;
  bool got = false;
  const auto deadline = Clock::now() + ms(cfg.connect_timeout_s);
  while (!got && !rt.shutdown->requested() && Clock::now() < deadline) {
    ws.wait_until(deadline);
    while (reader.take(m)) got = true;  // keep the newest
  }
  if (!got) {
    return no_answer(fmt::format("no camera image on DDS domain {} within {:.1f} s (is the camera running, "
                                 "with image.max_rate_hz > 0?)",
                                 rt.participant.domain_id, cfg.connect_timeout_s));
  }
  const cv::Mat out = evaluator::annotated_camera_image(m);
  if (!cv::imwrite(a.out.string(), out)) throw std::runtime_error("cannot write " + a.out.string());
  nlohmann::ordered_json j;
  j["out"] = a.out.string();
  j["episode"] = m.episode_id();
  j["step"] = m.step();
  j["visible"] = m.visible();
  j["width"] = m.width();
  j["height"] = m.height();
  std::cout << j.dump() << std::endl;
  return 0;
}

struct TrainArgs {
  bool in_process = false;
  learner::LearnerRunOptions run;
  std::vector<std::string> learner_overrides;  // --set
  std::vector<std::string> service_overrides;  // --service-set SERVICE:KEY=VALUE
};


// The learner's core and N whole closed loops in this process (in_process_training.hpp). Configs
// come from where the services take theirs (the config directory), so the run equals a
// multi-process one started from it with the same settings.
int train_in_process(const TrainArgs& a, const WorldConfig& world, bool print_config) {
  if (!a.in_process) {
    throw std::invalid_argument("spikeservo train runs in this process (--in-process); to train over DDS, with "
                                "the services as processes, use deploy/train.sh");
  }
  std::vector<std::string> overrides = a.learner_overrides;
  a.run.append_overrides(overrides);
  const auto cfg = config::load_file<learner::LearnerConfig>(config_dir() / "snn_learner.yaml", overrides);
  const auto configs = harness::ClosedLoopConfigs::load(config_dir(), harness::parse_service_sets(a.service_overrides));
  if (print_config) {  // the learner's, as snn_learner --print-config prints it
    std::fputs((config::to_yaml_string(cfg) + "\n").c_str(), stdout);
    return 0;
  }
  learner::SnnLearner learner(cfg, world.task);
  if (a.run.resume) {
    learner.resume();
  } else {
    learner.start_fresh();
  }
  fmt::print(stderr, "{} (in process)\n", learner::training_start_line(cfg, learner));
  dds::ShutdownSignal shutdown;
  harness::InProcessTraining training(learner, world, configs);
  learner::TrainingProgress progress(cfg, learner.episodes_handled(), stdout, isatty(STDOUT_FILENO) == 1);
  const bool done = training.run([&] { return shutdown.requested(); },
                                 [&](const learner::EpisodeRecord& r) { progress.handled(r); });
  progress.finish();
  if (!done) {
    fmt::print(stderr, "{}\n", learner::training_stopped_line(learner));
    return 0;
  }
  fmt::print(stderr, "{}\n", learner::training_end_line(learner, progress.progress().elapsed_s));
  return 0;
}

// The topic table (spikeservo/dds/topics.hpp), for people and for tools: make-certs.sh builds
// its grants from the JSON.
int print_topics(bool json, const std::string& ns) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const dds::TopicSpec& t : dds::all_topics()) {
    nlohmann::ordered_json readers = nlohmann::ordered_json::array(), publishers = nlohmann::ordered_json::array();
    for (auto r : t.reader_roles) {
      if (!r.empty()) readers.push_back(std::string(r));
    }
    for (auto p : t.publishers) {
      if (!p.empty()) publishers.push_back(std::string(p));
    }
    j.push_back({{"name", std::string(t.name)},
                 {"dds_name", dds::topic_name(t, ns)},
                 {"type", std::string(t.type)},
                 {"scope", t.scope == dds::Scope::Worker ? "worker" : "global"},
                 {"writer_role", std::string(t.writer_role)},
                 {"reader_roles", readers},
                 {"publishers", publishers}});
  }
  if (json) {
    std::cout << j.dump() << std::endl;
    return 0;
  }
  std::printf("%-32s %-32s %-7s %-8s %-26s %s\n", "DDS TOPIC", "TYPE", "SCOPE", "WRITER", "READERS", "PUBLISHERS");
  for (const auto& t : j) {
    std::string readers, publishers;
    for (const auto& r : t["reader_roles"]) readers += (readers.empty() ? "" : ",") + r.get<std::string>();
    for (const auto& p : t["publishers"]) publishers += (publishers.empty() ? "" : ",") + p.get<std::string>();
    std::printf("%-32s %-32s %-7s %-8s %-26s %s\n", t["dds_name"].get<std::string>().c_str(),
                t["type"].get<std::string>().c_str(), t["scope"].get<std::string>().c_str(),
                t["writer_role"].get<std::string>().c_str(), readers.c_str(), publishers.c_str());
  }
  return 0;
}

int run(int argc, char** argv) {
  CLI::App app{"spikeservo: operate the spikeservo services over DDS"};
  app.require_subcommand(1);
  app.fallthrough();  // shared flags (--domain, --log-level, ...) may follow the subcommand
  ServiceOptions options;
  options.log_level = "warn";  // the CLI's output is its answer; keep the log quiet
  add_service_options(app, options, "cli");

  EpisodeArgs ep;
  ep.physics_config = config_dir() / "physics.yaml";
  ep.expert_config = config_dir() / "expert.yaml";
  auto* episode_cmd = app.add_subcommand("episode", "run one episode and print one JSON line");
  episode_cmd->add_option("--seed", ep.seed, "seed of the initial pose and the episode's randomness")->capture_default_str();
  episode_cmd->add_option("--steps", ep.steps, "control steps")->capture_default_str()->check(CLI::Range(1U, 1000000U));
  episode_cmd->add_option("--source", ep.source, "expert|snn|external|none (none = keep the current selection)")
      ->capture_default_str();
  episode_cmd->add_option("--episode-id", ep.episode_id, "episode id (default: unique)");
  episode_cmd->add_option("--pose", ep.pose, "initial position x y z [m] instead of the seeded sample")->expected(3);
  episode_cmd->add_option("--timeout", ep.timeout_s, "give up after this many seconds (0 = never)");
  episode_cmd->add_flag("--in-process", ep.in_process, "run physics and expert in this process, without DDS");
  episode_cmd->add_option("--physics-config", ep.physics_config, "physics config for --in-process")->capture_default_str();
  episode_cmd->add_option("--expert-config", ep.expert_config, "expert config for --in-process")->capture_default_str();
  episode_cmd->add_option("--actions", ep.actions_file,
                          "fly as the EXTERNAL source: a CSV with header vx,vy,vz, row k answering State(k) [m/s]")
      ->excludes("--source");
  episode_cmd->add_option("--record", ep.record_file, "write every State of the episode as a JSON line to this file");

  SelectArgs sel;
  auto* select_cmd = app.add_subcommand("select", "switch the command source physics obeys");
  select_cmd->add_option("source", sel.source, "expert|snn|external")->required();
  select_cmd->add_option("--at-step", sel.at_step, "switch exactly at this step instead of the next one");
  select_cmd->add_option("--episode", sel.episode_id, "with --at-step: the episode (default: the running one)");

  StatusArgs st;
  auto* status_cmd = app.add_subcommand("status", "show the running services");
  status_cmd->add_option("--wait", st.wait_for, "wait until these nodes are up and connected to each other")
      ->delimiter(',');
  status_cmd->add_option("--timeout", st.timeout_s, "with --wait: give up after this many seconds")->capture_default_str();
  status_cmd->add_flag("--json", st.json, "print JSON");
  status_cmd->add_flag("--quiet", st.quiet, "print nothing on success");

  SnapshotArgs snap;
  auto* snapshot_cmd = app.add_subcommand("snapshot", "write the camera's current view, detection drawn, as an image");
  snapshot_cmd->add_option("--out", snap.out, "output file (.png, .jpg)")->capture_default_str();

  WeightsPublishArgs wp;
  auto* weights_cmd = app.add_subcommand("weights", "SNN weights for the inference service");
  weights_cmd->require_subcommand(1);
  auto* publish_cmd =
      weights_cmd->add_subcommand("publish", "check a weights file and publish it on the latched SnnWeights topic");
  publish_cmd->add_option("file", wp.file, "safetensors weights file")->required();
  publish_cmd->add_option("--version", wp.version, "SnnWeights version (> 0)")
      ->capture_default_str()
      ->check(CLI::Range(1U, std::numeric_limits<std::uint32_t>::max()));
  publish_cmd->add_option("--note", wp.note, "free text sent with the weights (default: the file name)");
  wp.inference.add_to(publish_cmd);

  evaluator::EvaluateOptions ev;
  InferenceModelArgs eval_inference;
  auto* eval_cmd = app.add_subcommand(
      "evaluate", "fly the expert and the SNN, each alone, from the same seeded poses; write runs and metrics to --out");
  eval_cmd->add_option("--weights", ev.weights, "the SNN's weights (safetensors); snn_inference flies them")->required();
  eval_cmd->add_option("--poses", ev.poses, "initial poses")->capture_default_str()->check(CLI::Range(1U, 100000U));
  eval_cmd->add_option("--seed", ev.seed, "seed of the held-out poses")->capture_default_str();
  eval_cmd->add_option("--steps", ev.steps, "control steps per run")->capture_default_str()->check(CLI::Range(3U, 100000U));
  eval_cmd->add_option("--out", ev.out, "output directory (runs/, frames/, summary.json, summary.md)")->capture_default_str();
  eval_cmd->add_option("--frames", ev.frames_per_run, "camera frames kept from each run of the first pose (frames/)")
      ->capture_default_str();
  eval_cmd->add_option("--workers", ev.workers,
                       "worker sets flying runs at once (over DDS: namespaces w1..wN, deploy/up.sh --workers N)")
      ->capture_default_str()
      ->check(CLI::Range(1U, learner::kMaxWorkers));
  eval_cmd->add_flag("--in-process", ev.in_process,
                     "fly the runs with N closed loops in this process (threads), without DDS or services");
  std::vector<std::string> eval_service_set;
  eval_cmd->add_option("--service-set", eval_service_set,
                       "with --in-process: override a key of a worker service's config, SERVICE:KEY=VALUE");
  eval_inference.add_to(eval_cmd);

  std::filesystem::path report_dir, report_train_log;
  auto* report_cmd = app.add_subcommand("report", "draw the paper's figures from an evaluation and write DIR/report.html");
  report_cmd->add_option("dir", report_dir, "the --out directory of spikeservo evaluate")->required();
  report_cmd->add_option("--train-log", report_train_log, "the learner's train_log.jsonl, for the training curves");

  TrainArgs tr;
  auto* train_cmd = app.add_subcommand(
      "train", "train the SNN by imitation of the expert with N whole closed loops in this process (--in-process); "
               "the run equals deploy/train.sh's with the same settings");
  train_cmd->add_flag("--in-process", tr.in_process, "run the learner and the worker sets in this process, without DDS");
  train_cmd->add_option("--episodes", tr.run.episodes, "episodes to train (default: config episodes)");
  train_cmd->add_option("--dagger", tr.run.dagger_beta, "probability that the SNN flies (DAgger beta), 0..1");
  train_cmd->add_option("--workers", tr.run.workers, "worker sets, each on its own thread")
      ->check(CLI::Range(1U, learner::kMaxWorkers));
  train_cmd->add_option("--run-dir", tr.run.run_dir, "where checkpoints/ and train_log.jsonl go (as snn_learner)");
  train_cmd->add_flag("--resume", tr.run.resume, "continue the run in the run directory from its last checkpoint");
  train_cmd->add_option("--set", tr.learner_overrides, "override a key of the learner's config (snn_learner.yaml)");
  train_cmd->add_option("--service-set", tr.service_overrides,
                        "override a key of a worker service's config: SERVICE:KEY=VALUE (physics, expert, camera, "
                        "snn_inference)");

  bool topics_json = false;
  auto* topics_cmd = app.add_subcommand("topics", "list every topic: DDS name, type, scope, QoS roles, publishers");
  topics_cmd->add_flag("--json", topics_json, "print JSON");

  CLI11_PARSE(app, argc, argv);
  init_logging("cli", options.log_level);
  const auto cfg = options.load_config<CliConfig>();
  const auto world = options.load_world();
  if (episode_cmd->parsed()) {
    const EpisodeRequest r = make_request(ep, world);
    if (ep.in_process) return episode_in_process(ep, r, world);
    dds::NodeRuntime rt = dds::make_node_runtime(options);
    return episode_over_dds(ep, r, world, cfg, rt);
  }
  if (publish_cmd->parsed()) {
    const SnnWeightsUpdate packet = weights_packet(wp);
    dds::NodeRuntime rt = dds::make_node_runtime(options);
    return weights_publish(packet, cfg, rt);
  }
  if (report_cmd->parsed()) return report(report_dir, report_train_log);
  if (train_cmd->parsed()) return train_in_process(tr, world, options.print_config);
  if (topics_cmd->parsed()) return print_topics(topics_json, resolve_namespace(options.ns));
  if (eval_cmd->parsed()) {
    if (ev.in_process) {
      auto overrides = harness::parse_service_sets(eval_service_set);
      auto configs = harness::ClosedLoopConfigs::load(config_dir(), overrides);
      // The model the weights must fit is the one --inference-config/--inference-set name.
      auto& inference_overrides = overrides["snn_inference"];
      inference_overrides.insert(inference_overrides.begin(), eval_inference.overrides.begin(),
                                 eval_inference.overrides.end());
      configs.inference = config::load_file<snn_inference::SnnInferenceConfig>(eval_inference.config, inference_overrides);
      dds::ShutdownSignal shutdown;
      return harness::evaluate_in_process(ev, world, configs, [&] { return shutdown.requested(); });
    }
    if (!eval_service_set.empty()) throw std::invalid_argument("--service-set needs --in-process (over DDS the services have their own configs)");
    const auto inference = eval_inference.load();
    ev.connect_timeout_s = cfg.connect_timeout_s;
    dds::NodeRuntime rt = dds::make_node_runtime(options);
    return evaluator::run_evaluation(ev, world, inference.model, rt);
  }
  dds::NodeRuntime rt = dds::make_node_runtime(options);
  if (select_cmd->parsed()) return select_source(sel, cfg, rt);
  if (snapshot_cmd->parsed()) return snapshot(snap, cfg, rt);
  return status(st, cfg, rt);
}

}  // namespace
}  // namespace spikeservo::cli

int main(int argc, char** argv) {
  return spikeservo::run_main([&] { return spikeservo::cli::run(argc, argv); });
}
