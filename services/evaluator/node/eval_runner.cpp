#include "eval_runner.hpp"

#include "camera_image_frame.hpp"

#include "spikeservo/common/duration.hpp"
#include "spikeservo/common/episode_ids.hpp"
#include "spikeservo/common/episode_progress.hpp"
#include "spikeservo/common/worker_namespace.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"

#include <spdlog/spdlog.h>
#include <spikeservo/msg/CameraImagePubSubTypes.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/EpisodeRequestPubSubTypes.h>
#include <spikeservo/msg/EpisodeStatusPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/SnnTelemetryPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <fmt/format.h>

#include <chrono>
#include <memory>
#include <stdexcept>

namespace spikeservo::evaluator {
namespace {

namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// One worker set's topics, in its namespace, and the run it is flying.
struct EvalLink {
  EvalLink(dds::Participant& p, std::string namespace_name)
      : ns(std::move(namespace_name)),
        requests(p, dds::topics::kEpisodeRequest, ns),
        states(p, dds::topics::kState, ns, dds::qos::kRecorder),
        features(p, dds::topics::kFeatures, ns, dds::qos::kRecorder),
        commands(p, dds::topics::kCommand, ns, dds::qos::kRecorder),
        telemetry(p, dds::topics::kSnnTelemetry, ns, dds::qos::kRecorder),
        status(p, dds::topics::kEpisodeStatus, ns, dds::qos::kEvents),
        images(p, dds::topics::kCameraImage, ns, dds::qos::kLatched) {}

  [[nodiscard]] std::string name() const { return ns.empty() ? std::string("the default namespace") : ns; }

  std::string ns;
  dds::Writer<wire::EpisodeRequestPubSubType> requests;
  dds::Reader<wire::StatePubSubType> states;
  dds::Reader<wire::FeaturesPubSubType> features;
  dds::Reader<wire::CommandPubSubType> commands;
  dds::Reader<wire::SnnTelemetryPubSubType> telemetry;
  dds::Reader<wire::EpisodeStatusPubSubType> status;
  dds::Reader<wire::CameraImagePubSubType> images;
  EpisodeProgress progress;
  EpisodeRequest request;                  // of the run in flight: written again until physics starts it
  std::optional<EvalRecording> recording;  // the run in flight
  std::size_t job = 0;
};

class DdsFleet final : public EvalFleet {
 public:
  DdsFleet(dds::NodeRuntime& rt, const EvaluateOptions& o, const TaskConfig& task, std::uint32_t weights_version)
      : rt_(rt), o_(o), task_(task), version_(weights_version), participant_(rt.participant),
        weights_(participant_, dds::topics::kSnnWeights) {
    for (std::uint32_t i = 0; i < o.workers; ++i) {
      links_.push_back(std::make_unique<EvalLink>(participant_, o.workers == 1 ? rt.ns : worker_namespace(i, o.workers)));
      EvalLink& l = *links_.back();
      ws_.attach(l.states.data_condition())
          .attach(l.features.data_condition())
          .attach(l.commands.data_condition())
          .attach(l.telemetry.data_condition())
          .attach(l.status.data_condition())
          .attach(l.images.data_condition());
    }
    ws_.attach(rt.shutdown->guard());
  }

  // Everyone the runs need in every worker; the message names the first one missing.
  std::optional<std::string> connect() {
    const auto t = seconds_to_ms(o_.connect_timeout_s);
    for (auto& lp : links_) {
      EvalLink& l = *lp;
      const auto in = [&](const char* who) { return fmt::format("{} ({})", who, l.name()); };
      if (!l.requests.wait_for_matched(1, t) || !l.status.wait_for_matched(1, t)) return in("physics");
      if (!l.features.wait_for_matched(1, t)) return in("the camera");
      if (!l.telemetry.wait_for_matched(1, t)) return in("snn_inference");
      if (!l.commands.wait_for_matched(2, t)) return in("the expert");  // expert + snn_inference
      if (!l.states.wait_for_matched(1, t)) return in("physics (State)");
    }
    // Every worker's snn_inference must hold the weights.
    if (!weights_.wait_for_matched(static_cast<int>(links_.size()), t)) {
      return links_.size() == 1 ? std::string("snn_inference (SnnWeights reader)")
                                : fmt::format("snn_inference in each of the {} workers (SnnWeights readers)", links_.size());
    }
    std::vector<const dds::EndpointInfo*> all{&weights_};
    for (const auto& l : links_) {
      for (const dds::EndpointInfo* e : std::initializer_list<const dds::EndpointInfo*>{
               &l->requests, &l->status, &l->features, &l->telemetry, &l->commands, &l->states, &l->images}) {
        all.push_back(e);
      }
    }
    dds::wait_for_settled_matches(all, dds::kMatchSettle, dds::kMatchSettleLimit,
                                  [&] { return !rt_.shutdown->requested(); });
    return std::nullopt;
  }

  bool publish(const SnnWeightsUpdate& w) {
    weights_.write(msgs::to_msg(w));
    return weights_.wait_for_acknowledgments(10s);
  }

  [[nodiscard]] std::uint32_t size() const override { return static_cast<std::uint32_t>(links_.size()); }

  void fly(std::uint32_t worker, std::size_t index, const EvalJob& job) override {
    EvalLink& l = *links_[worker];
    drain(l, Clock::now());  // leftovers of the run before
    const std::uint32_t id = ids_.next();
    l.recording.emplace(job, id, o_.steps, o_.frames_per_run);
    l.job = index;
    l.request = evaluation_request(job, id, o_.steps, task_, version_);
    l.requests.write(msgs::to_msg(l.request));
    if (!l.requests.wait_for_acknowledgments(10s)) spdlog::warn("episode {} ({}): physics did not acknowledge", id, l.name());
    l.progress.begin(id, Clock::now(),
                     {30s, 30s + std::chrono::milliseconds(100) * o_.steps, seconds_to_ms(o_.sample_grace_s)});
  }

  std::optional<Flown> next() override {
    for (;;) {
      if (rt_.shutdown->requested()) return std::nullopt;
      auto until = Clock::now() + 250ms;
      for (const auto& l : links_) {
        if (l->progress.busy()) until = std::min(until, l->progress.deadline());
      }
      ws_.wait_until(until);
      const auto now = Clock::now();
      for (std::uint32_t w = 0; w < links_.size(); ++w) {
        EvalLink& l = *links_[w];
        drain(l, now);
        if (!l.recording) continue;
        if (l.progress.resend_due(now)) l.requests.write(msgs::to_msg(l.request));
        const auto& finished = l.progress.finished();
        l.progress.update(now, finished && l.recording->complete(finished->steps_completed));
        if (l.progress.done()) return take(w, l);
      }
    }
  }

 private:
  Flown take(std::uint32_t worker, EvalLink& l) {
    Flown f;
    f.worker = worker;
    f.job = l.job;
    const EvalRecording& r = *l.recording;
    const std::string what = fmt::format("episode {} ({} from pose {}, {})", r.episode_id(), to_string(r.job().controller),
                                         r.job().pose_index, l.name());
    const auto& finished = l.progress.finished();
    if (l.progress.ending() == EpisodeProgress::Ending::NotStarted) {
      spdlog::error("{}: physics did not start it within 30 s", what);
    } else if (l.progress.ending() != EpisodeProgress::Ending::Finished || !finished) {
      spdlog::error("{}: no EpisodeStatus(FINISHED) in time", what);
    } else if (finished->outcome == EpisodeOutcome::Rejected) {
      throw std::runtime_error(fmt::format("physics rejected {}: {}", what, finished->reason));
    } else if (!r.complete(finished->steps_completed)) {
      spdlog::error("{}: samples missing after {:.1f} s", what, o_.sample_grace_s);
    } else {
      f.run = r.finish(*finished);
      f.frames = l.recording->take_frames();
    }
    l.recording.reset();
    l.progress.reset();
    return f;
  }

  void drain(EvalLink& l, Clock::time_point now) {
    EvalRecording* r = l.recording ? &*l.recording : nullptr;
    while (l.states.take(state_msg_)) {
      if (const auto s = msgs::from_msg(state_msg_); s && r != nullptr) r->add_state(*s);
    }
    while (l.features.take(features_msg_)) {
      if (r != nullptr) r->add_features(msgs::from_msg(features_msg_));
    }
    while (l.commands.take(command_msg_)) {
      if (const auto c = msgs::from_msg(command_msg_); c && r != nullptr) r->add_command(*c);
    }
    while (l.telemetry.take(telemetry_msg_)) {
      if (r != nullptr) r->add_telemetry(msgs::from_msg(telemetry_msg_));
    }
    while (l.images.take(image_msg_)) {
      if (r == nullptr || !r->wants_frame(image_msg_.episode_id(), image_msg_.step())) continue;
      try {
        r->add_frame(image_msg_.step(), annotated_camera_image(image_msg_));
      } catch (const std::exception& e) {
        spdlog::warn("episode {}: {}", r->episode_id(), e.what());
      }
    }
    wire::EpisodeStatus m;
    while (l.status.take(m)) {
      if (const auto s = msgs::from_msg(m)) l.progress.on_status(*s, now);
    }
  }

  dds::NodeRuntime& rt_;
  const EvaluateOptions& o_;
  TaskConfig task_;
  std::uint32_t version_;
  dds::Participant participant_;
  dds::Writer<wire::SnnWeightsPubSubType> weights_;
  std::vector<std::unique_ptr<EvalLink>> links_;
  dds::WaitSet ws_;
  wire::State state_msg_;
  wire::Features features_msg_;
  wire::Command command_msg_;
  wire::SnnTelemetry telemetry_msg_;
  wire::CameraImage image_msg_;
  EpisodeIds ids_;
};

}  // namespace

int run_evaluation(const EvaluateOptions& o, const WorldConfig& world, const snn::SnnModelConfig& model,
                   dds::NodeRuntime& rt) {
  const SnnWeightsUpdate packet = evaluation_weights(o.weights, model);
  DdsFleet fleet(rt, o, world.task, packet.version);
  if (const auto missing = fleet.connect()) {
    std::fprintf(stderr, "spikeservo: no %s on DDS domain %d within %.0f s (start them with deploy/up.sh fly-snn "
                         "--weights W, or for N workers up.sh --workers N physics camera expert snn_inference)\n",
                 missing->c_str(), rt.participant.domain_id, o.connect_timeout_s);
    return 3;
  }
  if (!fleet.publish(packet)) {
    std::fprintf(stderr, "spikeservo: snn_inference did not acknowledge the weights\n");
    return 3;
  }
  if (rt.shutdown->requested()) return 3;
  return evaluate(o, world.task, eval_config_for(model), packet.version, fleet);
}

}  // namespace spikeservo::evaluator
