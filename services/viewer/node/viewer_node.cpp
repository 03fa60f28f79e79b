#include "viewer_node.hpp"

#include "node/camera_image_frame.hpp"
#include "spikeservo/common/process_tuning.hpp"
#include "spikeservo/common/worker_namespace.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"
#include "spikeservo/dds/source_selector.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/viewer/camera_jpeg_encoder.hpp"
#include "spikeservo/viewer/viewer_hub.hpp"

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <deque>
#include <map>
#include <memory>
#include <mutex>

namespace spikeservo::viewer {
namespace {

namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;

std::uint64_t wall_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

ViewerTopicNames topic_names() {
  namespace t = dds::topics;
  return {std::string(t::kState.spec.name),         std::string(t::kCommand.spec.name),
          std::string(t::kFeatures.spec.name),      std::string(t::kSnnTelemetry.spec.name),
          std::string(t::kEpisodeStatus.spec.name), std::string(t::kSourceSwitch.spec.name),
          std::string(t::kCameraImage.spec.name),   std::string(t::kNodeStatus.spec.name),
          std::string(t::kSourceSelect.spec.name)};
}

// A reader that exists only while a client watches what it feeds: created when a channel made
// from it gets a subscriber, removed a while after the last one left.
template <class PubSubType>
struct OnDemand {
  std::optional<dds::Reader<PubSubType>> reader;
  Clock::time_point unwatched_since{};
  template <class Topic>
  void sync(bool watched, dds::Participant& p, const Topic& topic, const std::string& ns, std::chrono::microseconds throttle) {
    const auto now = Clock::now();
    if (watched) {
      if (!reader) reader.emplace(p, topic, ns, dds::qos::kViewer, throttle);
      unwatched_since = {};
    } else if (reader) {
      if (unwatched_since == Clock::time_point{}) unwatched_since = now;
      if (now - unwatched_since > kLinger) reader.reset();
    }
  }
  static constexpr std::chrono::seconds kLinger{2};  // a client that re-subscribes at once keeps its reader
};

// The interval a per-step reader asks its writers for: half the period the hub sends at, so that
// the hub still has a fresh sample for each message; zero (every sample) when throttling at the
// source is off.
std::chrono::microseconds source_interval(const ViewerConfig& cfg, double rate_hz) {
  if (!cfg.throttle_at_source || rate_hz <= 0.0) return {};
  return std::chrono::microseconds(static_cast<std::int64_t>(0.5e6 / rate_hz));
}

// One worker namespace's readers. The per-step ones exist only while watched, and are drained at
// twice the stream rate instead of waking the viewer for every sample. They use the viewer QoS
// role (best effort, newest only): a viewer never holds a writer back, and a reliable State reader
// cost the viewer ~5 times the CPU per sample of a best-effort one (docs/viewer.md), which a
// lockstep on two cores pays for. Throttled (dds/throttle_filter.hpp), the writers send them only
// about twice what the hub sends on; the path is drawn from the States they let through.
struct Space {
  Space(dds::Participant& p, const std::string& ns)
      : episode_status(p, dds::topics::kEpisodeStatus, ns, dds::qos::kEvents),
        switches(p, dds::topics::kSourceSwitch, ns, dds::qos::kEvents) {}
  void attach(dds::WaitSet& ws) { ws.attach(episode_status.data_condition()).attach(switches.data_condition()); }
  void sync(dds::Participant& p, const std::string& ns, const ViewerHub& hub, const ViewerConfig& cfg) {
    const auto stream = source_interval(cfg, cfg.stream_rate_hz);
    state.sync(hub.watched(ns, Feed::State), p, dds::topics::kState, ns, stream);
    command.sync(hub.watched(ns, Feed::Command), p, dds::topics::kCommand, ns, stream);
    features.sync(hub.watched(ns, Feed::Features), p, dds::topics::kFeatures, ns, stream);
    telemetry.sync(hub.watched(ns, Feed::Telemetry), p, dds::topics::kSnnTelemetry, ns, stream);
    image.sync(hub.watched(ns, Feed::Image), p, dds::topics::kCameraImage, ns, source_interval(cfg, cfg.image_rate_hz));
  }
  OnDemand<wire::StatePubSubType> state;
  OnDemand<wire::CommandPubSubType> command;
  OnDemand<wire::FeaturesPubSubType> features;
  OnDemand<wire::SnnTelemetryPubSubType> telemetry;
  OnDemand<wire::CameraImagePubSubType> image;
  dds::Reader<wire::EpisodeStatusPubSubType> episode_status;
  dds::Reader<wire::SourceSwitchPubSubType> switches;
};

class ViewerNode {
 public:
  ViewerNode(dds::NodeRuntime& rt, const ViewerConfig& cfg, const WorldConfig& world, bool allow_control)
      : shutdown_(*rt.shutdown),
        cfg_(cfg),
        allow_control_(allow_control),
        participant_(rt.participant),
        node_status_reader_(participant_, dds::topics::kNodeStatus, {}, dds::qos::kLatched),
        reporter_(participant_, rt.node),
        server_(server_options(cfg, allow_control), [this](const ClientMessage& m) { queue(m); }),
        hub_(cfg, world, topic_names(), server_),
        jpeg_(cfg.image_downsample, cfg.jpeg_quality) {
    reporter_.track(node_status_reader_);
    ws_.attach(shutdown_.guard()).attach(wake_).attach(node_status_reader_.data_condition());
    add_namespace(rt.ns);
    spdlog::info("viewer: Foxglove WebSocket server on ws://{}:{} ({}); client control {}", cfg.address, server_.port(),
                 kFoxgloveSubprotocol, allow_control ? "allowed" : "refused");
  }

  void run() {
    reporter_.set_state(dds::NodeState::Running);
    while (!shutdown_.requested()) {
      // Lifecycle topics and client messages wake the loop; per-step topics are polled.
      ws_.wait(poll_period_);
      wake_.set_trigger_value(false);
      const std::uint64_t now = wall_ns();
      drain_node_status(now);
      for (auto& [ns, sp] : spaces_) {
        sp->sync(participant_, ns, hub_, cfg_);
        drain(ns, *sp, now);
      }
      handle_client_messages();
      service_requests();
      const auto st = server_.stats();
      reporter_.set_detail(fmt::format("port={} clients={} sent={} dropped={} namespaces={}", server_.port(), st.clients_now,
                                       st.frames_sent, st.frames_dropped, spaces_.size()));
      reporter_.publish_if_due();
    }
    reporter_.set_state(dds::NodeState::Stopping);
    reporter_.publish_now();
    const auto st = server_.stats();
    spdlog::info("viewer: shutting down after {} clients, {} messages sent, {} missed by slow clients", st.clients_seen,
                 st.frames_sent, st.frames_dropped);
  }

 private:
  // A client's selection in flight. Its writer lives only as long as the request: a latched
  // SourceSelect left behind would be applied again by a physics that (re)joins later.
  struct Request {
    ClientId client = 0;
    std::string ns;
    SourceSelect select;
    std::unique_ptr<dds::Writer<wire::SourceSelectPubSubType>> writer;
    Clock::time_point deadline;
  };

  static FoxgloveServerOptions server_options(const ViewerConfig& cfg, bool allow_control) {
    FoxgloveServerOptions o;
    o.address = cfg.address;
    o.port = static_cast<std::uint16_t>(cfg.port);
    o.client_publish = allow_control;
    o.max_client_backlog_bytes = static_cast<std::size_t>(cfg.max_client_backlog_kib) * 1024U;
    return o;
  }

  void add_namespace(const std::string& ns) {
    if (spaces_.count(ns) != 0) return;
    if (const auto why = namespace_problem(ns)) {
      spdlog::warn("viewer: ignoring namespace '{}': {}", ns, *why);
      return;
    }
    if (spaces_.size() >= kMaxNamespaces) {
      spdlog::warn("viewer: already showing {} namespaces; ignoring '{}'", kMaxNamespaces, ns);
      return;
    }
    auto sp = std::make_unique<Space>(participant_, ns);
    sp->attach(ws_);
    hub_.add_namespace(ns);
    spdlog::info("viewer: showing namespace '{}'", ns);
    spaces_.emplace(ns, std::move(sp));
  }

  void drain_node_status(std::uint64_t now) {
    wire::NodeStatus m;
    while (node_status_reader_.take(m)) {
      const NodeReport n = msgs::from_msg(m);
      // A worker's physics names its namespace: its topics get channels from then on.
      const std::string_view node = n.node;
      if (node == "physics" || (node.size() > 8 && node.substr(node.size() - 8) == "/physics")) {
        add_namespace(std::string(namespace_of(node)));
      }
      hub_.on_node_status(n, now);
    }
  }

  void drain(const std::string& ns, Space& sp, std::uint64_t now) {
    while (sp.state.reader && sp.state.reader->take(state_msg_)) {
      if (auto s = msgs::from_msg(state_msg_)) hub_.on_state(ns, *s, now);
    }
    wire::Command c;
    while (sp.command.reader && sp.command.reader->take(c)) {
      if (auto v = msgs::from_msg(c)) hub_.on_command(ns, *v, now);
    }
    wire::Features f;
    while (sp.features.reader && sp.features.reader->take(f)) hub_.on_features(ns, msgs::from_msg(f), now);
    wire::SnnTelemetry t;
    while (sp.telemetry.reader && sp.telemetry.reader->take(t)) hub_.on_telemetry(ns, msgs::from_msg(t), now);
    wire::EpisodeStatus e;
    while (sp.episode_status.take(e)) {
      if (auto s = msgs::from_msg(e)) hub_.on_episode_status(ns, *s, now);
    }
    while (sp.image.reader && sp.image.reader->take(image_msg_)) {
      if (!hub_.image_due(ns, now)) continue;
      try {
        hub_.on_camera_jpeg(ns,
                            jpeg_.encode(evaluator::camera_image_view(image_msg_), image_msg_.episode_id(),
                                         image_msg_.step(), image_msg_.visible(),
                                         evaluator::camera_image_corners(image_msg_)),
                            now);
      } catch (const std::exception& ex) {
        spdlog::warn("viewer: skipping a camera image: {}", ex.what());
      }
    }
    const auto on_switch = [&](const SourceSwitch& s) {
      hub_.on_source_switch(ns, s, now);
      auto it = requests_.find(s.requested_by);
      if (it == requests_.end()) return;
      server_.send_status(it->second.client, StatusLevel::Info, describe(s));
      requests_.erase(it);
    };
    wire::SourceSwitch m;
    while (sp.switches.take(m)) {
      if (auto s = msgs::from_msg(m)) on_switch(*s);
    }
  }

  static std::string describe(const SourceSwitch& s) {
    if (s.episode_id == 0) {
      return fmt::format("source {} selected between episodes: the next episode that names no source starts with it",
                         to_string(s.source));
    }
    return fmt::format("source {} -> {} at step {} of episode {}{}", to_string(s.previous_source), to_string(s.source),
                       s.effective_step, s.episode_id, s.late ? " (late: it was scheduled earlier)" : "");
  }

  // Called on the server's thread: handled on this one, where the DDS writers live.
  void queue(const ClientMessage& m) {
    {
      std::lock_guard<std::mutex> lock(inbox_mutex_);
      if (inbox_.size() >= 64) return;  // a client flooding requests loses the excess
      inbox_.push_back(m);
    }
    wake_.set_trigger_value(true);
  }

  void handle_client_messages() {
    std::deque<ClientMessage> batch;
    {
      std::lock_guard<std::mutex> lock(inbox_mutex_);
      batch.swap(inbox_);
    }
    for (const ClientMessage& m : batch) handle(m);
  }

  void handle(const ClientMessage& m) {
    if (!allow_control_) {
      server_.send_status(m.client, StatusLevel::Error, "refused: this viewer was started without --allow-control");
      return;
    }
    const std::string select_name(dds::topics::kSourceSelect.spec.name);
    const Space* target = nullptr;
    std::string ns;
    for (auto& [name, sp] : spaces_) {
      if (m.topic == channel_topic(name, select_name)) {
        target = sp.get();
        ns = name;
      }
    }
    if (target == nullptr) {
      server_.send_status(m.client, StatusLevel::Error,
                          fmt::format("refused: clients may publish only a SourceSelect, on {} (or /<namespace>/{})",
                                      channel_topic("", select_name), select_name));
      return;
    }
    if (m.encoding != "json") {
      server_.send_status(m.client, StatusLevel::Error, "refused: a SourceSelect must be JSON-encoded");
      return;
    }
    auto parsed = parse_source_select(m.payload);
    if (auto* why = std::get_if<std::string>(&parsed)) {
      server_.send_status(m.client, StatusLevel::Error, "refused: " + *why);
      return;
    }
    if (requests_.size() >= kMaxRequests) {
      server_.send_status(m.client, StatusLevel::Error, "refused: too many selections in flight; try again shortly");
      return;
    }
    Request req{m.client, ns, std::get<SourceSelect>(parsed), nullptr, Clock::now() + kAnswerTimeout};
    req.select.requested_by = dds::SourceSelector::unique_tag(fmt::format("viewer client {}", m.client));
    // Transient-local: physics gets it once matched, also when that is after this write.
    try {
      req.writer = std::make_unique<dds::Writer<wire::SourceSelectPubSubType>>(participant_, dds::topics::kSourceSelect, ns);
    } catch (const std::exception& e) {  // e.g. a secure keystore without the viewer's grant
      server_.send_status(m.client, StatusLevel::Error,
                          fmt::format("refused: cannot publish SourceSelect in namespace '{}': {}", ns, e.what()));
      return;
    }
    if (!req.writer->write(msgs::to_msg(req.select))) {
      server_.send_status(m.client, StatusLevel::Error, "refused: the SourceSelect could not be written");
      return;
    }
    spdlog::info("viewer: client {} selects {} in namespace '{}'", m.client, to_string(req.select.source), ns);
    const std::string key = req.select.requested_by;
    requests_.emplace(key, std::move(req));
  }

  // A next-step selection ends with physics's SourceSwitch (drain()); a scheduled one once
  // physics has it (physics keeps it until its step); either fails when the deadline passes.
  void service_requests() {
    const auto now = Clock::now();
    for (auto it = requests_.begin(); it != requests_.end();) {
      Request& r = it->second;
      const bool scheduled = r.select.effective_step != SourceSelect::kNextStep;
      if (scheduled && r.writer->matched_count() > 0 && r.writer->wait_for_acknowledgments(std::chrono::milliseconds(0))) {
        server_.send_status(r.client, StatusLevel::Info,
                            fmt::format("source {} scheduled at step {}{}; physics applies it then", to_string(r.select.source),
                                        r.select.effective_step,
                                        r.select.episode_id != 0 ? fmt::format(" of episode {}", r.select.episode_id) : ""));
        it = requests_.erase(it);
      } else if (now > r.deadline) {
        server_.send_status(r.client, StatusLevel::Warning,
                            fmt::format("physics in namespace '{}' did not {} the selection within {} s", r.ns,
                                        scheduled ? "receive" : "report applying", kAnswerTimeout.count()));
        it = requests_.erase(it);
      } else {
        ++it;
      }
    }
  }

  static constexpr std::chrono::seconds kAnswerTimeout{5};
  static constexpr std::size_t kMaxRequests = 16;
  static constexpr std::size_t kMaxNamespaces = 32;

  dds::ShutdownSignal& shutdown_;
  const ViewerConfig& cfg_;
  const bool allow_control_;
  // Half the stream period: the per-step topics are drained about twice per message sent.
  const std::chrono::nanoseconds poll_period_{static_cast<std::int64_t>(0.5e9 / cfg_.stream_rate_hz)};
  dds::Participant participant_;
  dds::Reader<wire::NodeStatusPubSubType> node_status_reader_;
  dds::NodeStatusReporter reporter_;
  eprosima::fastdds::dds::GuardCondition wake_;
  dds::WaitSet ws_;
  // Before the server: its thread calls queue() until the server is destroyed, after them.
  std::mutex inbox_mutex_;
  std::deque<ClientMessage> inbox_;
  FoxgloveServer server_;
  ViewerHub hub_;
  std::map<std::string, std::unique_ptr<Space>> spaces_;
  std::map<std::string, Request> requests_;  // by requested_by
  wire::State state_msg_;
  wire::CameraImage image_msg_;
  CameraJpegEncoder jpeg_;
};

}  // namespace

int run_viewer_node(const ViewerOptions& options) {
  const auto world = options.service.load_world();
  const auto cfg = options.service.load_config<ViewerConfig>();
  if (options.service.print_config_if_requested(cfg)) return 0;
  dds::NodeRuntime rt = dds::make_node_runtime(options.service);
  // Before the participant, so that every thread Fast DDS starts inherits it.
  if (const auto err = lower_process_priority(cfg.niceness); !err.empty()) {
    spdlog::warn("viewer: {}; it keeps its priority", err);
  }
  ViewerNode node(rt, cfg, world, options.allow_control);
  node.run();
  return 0;
}

}  // namespace spikeservo::viewer
