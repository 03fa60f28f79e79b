#include "snn_learner_node.hpp"

#include "spikeservo/common/duration.hpp"
#include "spikeservo/common/episode_progress.hpp"
#include "spikeservo/common/worker_namespace.hpp"
#include "spikeservo/common/episode_ids.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_directory.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/snn_learner/training_progress.hpp"
#include "spikeservo/snn_learner/snn_learner.hpp"

#include <spdlog/spdlog.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <stdexcept>
#include <vector>

namespace spikeservo::learner {
namespace {

namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;


// One worker set's endpoints, in its namespace, and the attempt it is flying.
struct WorkerLink {
  WorkerLink(dds::Participant& p, std::string namespace_name)
      : ns(std::move(namespace_name)),
        features(p, dds::topics::kFeatures, ns, dds::qos::kRecorder),
        commands(p, dds::topics::kCommand, ns, dds::qos::kRecorder),
        status(p, dds::topics::kEpisodeStatus, ns, dds::qos::kEvents),
        requests(p, dds::topics::kEpisodeRequest, ns),
        physics_node(qualified_node_name(ns, "physics")),
        camera_node(qualified_node_name(ns, "camera")),
        expert_node(qualified_node_name(ns, "expert")),
        snn_inference_node(qualified_node_name(ns, "snn_inference")) {}

  [[nodiscard]] std::string name() const { return ns.empty() ? std::string("the default namespace") : ns; }

  std::string ns;
  dds::Reader<wire::FeaturesPubSubType> features;
  dds::Reader<wire::CommandPubSubType> commands;
  dds::Reader<wire::EpisodeStatusPubSubType> status;
  dds::Writer<wire::EpisodeRequestPubSubType> requests;
  // Its peers' node names ("w1/expert"), whose NodeStatus names their participants.
  std::string physics_node, camera_node, expert_node, snn_inference_node;
  EpisodeProgress progress;
  EpisodeRequest request;          // of the attempt in flight: written again until physics starts it
  std::optional<Attempt> attempt;  // in flight
  bool up = false;                 // connected and given plans
  Clock::time_point down_since{};  // when it went down (or the run began)
  Clock::time_point ready_since{};  // since when ready() has held while down (none: epoch)
};

class LearnerNode {
 public:
  LearnerNode(dds::NodeRuntime& rt, SnnLearner& learner)
      : shutdown_(*rt.shutdown),
        learner_(learner),
        participant_(rt.participant),
        weights_writer_(participant_, dds::topics::kSnnWeights),
        nodes_(participant_),
        reporter_(participant_, rt.node),
        tty_(isatty(STDOUT_FILENO) == 1) {
    const std::uint32_t n = learner.config().workers;
    // One worker: the namespace the learner runs in (none by default, as before workers).
    for (std::uint32_t i = 0; i < n; ++i) {
      workers_.push_back(std::make_unique<WorkerLink>(participant_, n == 1 ? rt.ns : worker_namespace(i, n)));
    }
    reporter_.track(weights_writer_);
    for (auto& w : workers_) {
      for (const dds::EndpointInfo* e :
           std::initializer_list<const dds::EndpointInfo*>{&w->features, &w->commands, &w->status, &w->requests}) {
        reporter_.track(*e);
      }
      ws_.attach(w->features.data_condition()).attach(w->commands.data_condition()).attach(w->status.data_condition());
    }
    ws_.attach(shutdown_.guard());  // NodeStatus is read on every wake-up, at least every kPeriod
  }

  int run() {
    reporter_.set_state(dds::NodeState::Starting);
    reporter_.refuse_duplicate();  // one learner per domain
    if (!connect()) return shutdown_.requested() ? 0 : 1;
    for (const SnnWeightsUpdate& w : learner_.announcements()) publish_weights(w);
    const auto& cfg = learner_.config();
    progress_.emplace(cfg, learner_.episodes_handled(), stdout, tty_);
    reporter_.set_state(dds::NodeState::Running);

    while (!learner_.done() && !shutdown_.requested()) {
      for (auto& w : workers_) {
        if (w->up && !w->progress.busy()) {
          const auto a = learner_.next_assignment();
          if (!a) break;
          start(*w, *a);
        }
      }
      auto until = Clock::now() + dds::NodeStatusReporter::kPeriod;
      for (const auto& w : workers_) {
        if (w->progress.busy()) until = std::min(until, w->progress.deadline());
      }
      ws_.wait_until(until);
      const auto now = Clock::now();
      nodes_.update();
      for (auto& w : workers_) poll(*w, now);
      // With no worker up, wait as long as at the start for one to come back (a restarted service).
      const bool none_up = std::none_of(workers_.begin(), workers_.end(), [](const auto& w) { return w->up; });
      if (!none_up) none_up_since_.reset();
      if (none_up && !none_up_since_) none_up_since_ = now;
      if (none_up && !shutdown_.requested() &&
          now - *none_up_since_ > seconds_to_ms(learner_.config().connect_timeout_s)) {
        throw std::runtime_error(fmt::format("no worker left ({}: {}); the last checkpoint is in {} (continue with "
                                             "--resume)",
                                             last_failure_.first, last_failure_.second,
                                             learner_.checkpoint_dir().string()));
      }
      learner_.train_ready([&](const SnnWeightsUpdate& w) { publish_weights(w); },
                           [&](const EpisodeRecord& r) { show(r); });
      reporter_.publish_if_due();
    }
    progress_->finish();
    reporter_.set_state(dds::NodeState::Stopping);
    reporter_.publish_now();
    if (!learner_.done()) {
      spdlog::info("{}", training_stopped_line(learner_));
      return 0;
    }
    spdlog::info("{}", training_end_line(learner_, progress_->progress().elapsed_s));
    return 0;
  }

 private:
  // What a worker still lacks before it can fly (nullopt: nothing): each peer by name, its
  // NodeStatus giving its participant, and that participant matched on the topic. Physics takes
  // its requests, its camera and expert supply the samples. A foreign endpoint on a topic (a test
  // client, an operator tool) is no named node's participant and stands in for none.
  [[nodiscard]] std::optional<std::string> lacking(const WorkerLink& w) const {
    const auto missing = [&](std::string_view kind, const std::string& node, std::string_view endpoint) {
      return fmt::format("no {} ({}{})", kind, endpoint,
                         nodes_.find(node) == nullptr ? "; no NodeStatus from " + node : std::string());
    };
    if (!nodes_.matched(w.requests, w.physics_node)) return missing("physics", w.physics_node, "EpisodeRequest reader");
    if (!nodes_.matched(w.status, w.physics_node)) return missing("physics", w.physics_node, "EpisodeStatus writer");
    if (!nodes_.matched(w.features, w.camera_node)) return missing("camera", w.camera_node, "Features writer");
    // Every step needs the expert's command (the target): its own writer must be matched before
    // the first request, or that episode's first commands could go to no one.
    if (!nodes_.matched(w.commands, w.expert_node)) return missing("expert", w.expert_node, "Command writer");
    // With DAgger the SNN flies from the first planned episode on: this worker's snn_inference
    // must have the announced weights before that episode's request.
    if (learner_.config().dagger.beta > 0.0 && !nodes_.matched(weights_writer_, w.snn_inference_node)) {
      return missing("snn_inference", w.snn_inference_node, "SnnWeights reader; needed for DAgger");
    }
    return std::nullopt;
  }
  [[nodiscard]] bool ready(const WorkerLink& w) const { return !lacking(w); }

  // Waits up to connect_timeout_s for every worker; starts with those that are there (once their
  // matches have settled), or keeps waiting while none is.
  bool connect() {
    const auto deadline = Clock::now() + seconds_to_ms(learner_.config().connect_timeout_s);
    const auto all_ready = [&] {
      return std::all_of(workers_.begin(), workers_.end(), [&](const auto& w) { return ready(*w); });
    };
    std::vector<std::string> present, missing;
    do {
      while (!all_ready() && Clock::now() < deadline) {
        if (shutdown_.requested()) return false;
        reporter_.publish_if_due();
        ws_.wait_until(std::min(deadline, Clock::now() + 50ms));
        nodes_.update();
        for (auto& w : workers_) discard(*w);
      }
      present.clear();
      missing.clear();
      for (auto& w : workers_) {
        if (ready(*w)) {
          dds::wait_for_settled_matches({&w->requests, &w->status, &w->features, &w->commands, &weights_writer_},
                                        dds::kMatchSettle, dds::kMatchSettleLimit, [&] {
                                          reporter_.publish_if_due();
                                          return !shutdown_.requested();
                                        });
        }
        nodes_.update();  // the settle may have taken seconds
        const auto lack = lacking(*w);
        w->up = !lack;  // a peer that went during the settle is waited for again
        w->down_since = Clock::now();
        if (lack) {
          missing.push_back(fmt::format("{}: {}", w->name(), *lack));
        } else {
          present.push_back(w->name());
        }
      }
      if (shutdown_.requested()) return false;
    } while (present.empty() && Clock::now() < deadline);
    if (present.empty()) {
      spdlog::error("no worker found on DDS domain {} within {:.0f} s ({}): start physics, camera, expert (and "
                    "snn_inference for DAgger) first, e.g. with deploy/train.sh",
                    participant_.domain_id(), learner_.config().connect_timeout_s, fmt::join(missing, "; "));
      return false;
    }
    if (!missing.empty()) {
      spdlog::warn("training with {} of {} workers ({} did not connect within {:.0f} s; used once they do); the "
                   "results depend on the {} configured, not on how many fly",
                   present.size(), workers_.size(), fmt::join(missing, ", "), learner_.config().connect_timeout_s,
                   workers_.size());
    }
    return true;
  }

  void start(WorkerLink& w, const Assignment& a) {
    discard(w);  // leftovers of an earlier attempt must not count for this one
    const EpisodePlan& plan = learner_.plan_at(a.index);
    Attempt at;
    at.index = a.index;
    at.episode_id = ids_.next();
    at.weights_version = a.weights_version;
    at.worker = w.ns;
    at.recorder = EpisodeRecorder(learner_.config().curriculum.end_steps);
    at.recorder.begin(at.episode_id, plan.num_steps);
    EpisodeRequest r = plan.request(at.episode_id);
    r.snn_weights_version = a.weights_version;
    if (!w.requests.write(msgs::to_msg(r)) || !w.requests.wait_for_acknowledgments(5s)) {
      spdlog::warn("episode {} ({}): physics did not acknowledge the request", at.episode_id, w.name());
    }
    const double timeout_s = learner_.config().episode_timeout_s > 0 ? learner_.config().episode_timeout_s
                                                                     : 10.0 + 0.5 * plan.num_steps;
    w.progress.begin(at.episode_id, Clock::now(),
                     {kStartTimeout, seconds_to_ms(timeout_s), seconds_to_ms(learner_.config().sample_grace_s)});
    reporter_.set_progress(at.episode_id, 0);
    w.request = r;
    w.attempt = std::move(at);
  }

  void poll(WorkerLink& w, Clock::time_point now) {
    drain(w, now);
    if (!w.up) {
      // Back once every peer it needs has been matched for kMatchSettle, and not before a lease
      // (5 s) has passed since it failed: by then a dead peer is unmatched, and a restarted one
      // is the one matched.
      if (!ready(w)) {
        w.ready_since = {};
        return;
      }
      if (w.ready_since == Clock::time_point{}) w.ready_since = now;
      if (now - w.ready_since < dds::kMatchSettle || now - w.down_since < kRejoinAfter) return;
      w.up = true;
      spdlog::info("worker {} is there: it flies from its next episode", w.name());
      return;
    }
    if (const auto lack = lacking(w)) return fail(w, "a service of it is gone: " + *lack);
    if (!w.attempt) return;
    if (w.progress.resend_due(now)) w.requests.write(msgs::to_msg(w.request));
    const auto& finished = w.progress.finished();
    w.progress.update(now, finished && w.attempt->recorder.complete(finished->steps_completed));
    if (!w.progress.done()) return;
    if (w.progress.ending() == EpisodeProgress::Ending::NotStarted) {
      return fail(w, fmt::format("physics did not start episode {} within {} s", w.attempt->episode_id,
                                 std::chrono::duration_cast<std::chrono::seconds>(kStartTimeout).count()));
    }
    w.attempt->status = finished;  // nullopt when Lost: the learner re-runs the plan
    learner_.attempt_finished(std::move(*w.attempt));
    w.attempt.reset();
    w.progress.reset();
  }

  // The worker cannot go on: its plan runs again on another (not counted as an attempt). Without
  // any worker left the run stops, resumable.
  void fail(WorkerLink& w, const std::string& why) {
    if (w.attempt) {
      spdlog::warn("worker {} failed during episode {} (index {}): {}; the plan runs again", w.name(),
                   w.attempt->episode_id, w.attempt->index, why);
      learner_.attempt_lost(w.attempt->index);
    } else {
      spdlog::warn("worker {} is gone: {}", w.name(), why);
    }
    w.attempt.reset();
    w.progress.reset();
    w.up = false;
    w.down_since = Clock::now();
    w.ready_since = {};
    last_failure_ = {w.name(), why};
  }

  void drain(WorkerLink& w, Clock::time_point now) {
    EpisodeRecorder* r = w.attempt ? &w.attempt->recorder : nullptr;
    while (w.features.take(features_msg_)) {
      if (r != nullptr) r->add_features(msgs::from_msg(features_msg_));
    }
    while (w.commands.take(command_msg_)) {
      if (const auto c = msgs::from_msg(command_msg_); c && r != nullptr) r->add_command(*c);
    }
    wire::EpisodeStatus m;
    while (w.status.take(m)) {
      if (const auto s = msgs::from_msg(m)) w.progress.on_status(*s, now);
    }
  }
  void discard(WorkerLink& w) { drain(w, Clock::now()); }

  // Latched, and acknowledged before the next request: snn_inference has it before that episode.
  void publish_weights(const SnnWeightsUpdate& w) {
    if (!weights_writer_.write(msgs::to_msg(w)) || !weights_writer_.wait_for_acknowledgments(10s)) {
      spdlog::warn("SnnWeights version {} was not acknowledged by every reader", w.version);
    }
    spdlog::info("published SnnWeights version {} ({} bytes, {} episodes trained)", w.version, w.blob.size(),
                 w.episodes_trained);
  }

  void show(const EpisodeRecord& r) {
    progress_->handled(r);
    reporter_.set_progress(r.episode_id, r.steps_completed);
    reporter_.set_detail(progress_->detail(r));
  }

  dds::ShutdownSignal& shutdown_;
  SnnLearner& learner_;
  dds::Participant participant_;
  dds::Writer<wire::SnnWeightsPubSubType> weights_writer_;
  dds::NodeDirectory nodes_;  // who the peers lacking() names are
  dds::NodeStatusReporter reporter_;
  std::vector<std::unique_ptr<WorkerLink>> workers_;
  dds::WaitSet ws_;
  wire::Features features_msg_;
  wire::Command command_msg_;
  static constexpr std::chrono::seconds kStartTimeout{20};
  static constexpr std::chrono::seconds kRejoinAfter{5};  // the participants' lease
  std::optional<Clock::time_point> none_up_since_;
  std::pair<std::string, std::string> last_failure_;  // worker, why
  EpisodeIds ids_;  // unique to this process: a restarted learner never reuses an id physics has seen
  bool tty_ = false;
  std::optional<TrainingProgress> progress_;
};

}  // namespace

int run_learner_node(const ServiceOptions& base, const LearnerRunOptions& run) {
  ServiceOptions options = base;
  run.append_overrides(options.overrides);
  const auto world = options.load_world();
  const auto cfg = options.load_config<LearnerConfig>();
  if (options.print_config_if_requested(cfg)) return 0;
  dds::NodeRuntime rt = dds::make_node_runtime(options);  // logging first: resume() reports what it found
  SnnLearner learner(cfg, world.task);
  if (run.resume) {
    learner.resume();
  } else {
    learner.start_fresh();
  }
  spdlog::info("{}", training_start_line(cfg, learner));
  LearnerNode node(rt, learner);
  return node.run();
}

}  // namespace spikeservo::learner
