#include "snn_inference_node.hpp"

#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"
#include "spikeservo/snn_inference/snn_inference.hpp"

#include <spdlog/spdlog.h>
#include <spikeservo/msg/CommandPubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/SnnTelemetryPubSubTypes.h>
#include <spikeservo/msg/SnnWeightsPubSubTypes.h>

#include <fmt/format.h>

#include <chrono>

namespace spikeservo::snn_inference {
namespace {

namespace wire = spikeservo::msg;

class SnnInferenceNode {
 public:
  SnnInferenceNode(dds::NodeRuntime& rt, SnnInference& core)
      : shutdown_(*rt.shutdown),
        participant_(rt.participant),
        features_reader_(participant_, dds::topics::kFeatures, rt.ns, dds::qos::kLockstep),
        weights_reader_(participant_, dds::topics::kSnnWeights, {}, dds::qos::kWeights),
        command_writer_(participant_, dds::topics::kCommand, rt.ns),
        telemetry_writer_(participant_, dds::topics::kSnnTelemetry, rt.ns),
        reporter_(participant_, rt.node),
        core_(core) {
    reporter_.track(features_reader_);
    reporter_.track(weights_reader_);
    reporter_.track(command_writer_);
    reporter_.track(telemetry_writer_);
    ws_.attach(features_reader_.data_condition())
        .attach(weights_reader_.data_condition())
        .attach(shutdown_.guard());
    // Weights that arrived just before an episode starts are the ones it flies.
    core_.set_hooks({[this](std::uint32_t) { drain_weights(); },
                     [this](std::uint32_t episode, const WeightsInfo& w) {
                       spdlog::info("episode {}: now flying weights version {}", episode, w.version);
                     }});
    update_detail();
  }

  void run() {
    reporter_.refuse_duplicate();  // one per kind and namespace
    reporter_.set_state(dds::NodeState::Idle);
    while (!shutdown_.requested()) {
      ws_.wait(dds::NodeStatusReporter::kPeriod);
      // Weights first, so weights acknowledged before an episode's request are there before its
      // first Features. Episode boundaries, and the weights version an episode flies, come from
      // the Features themselves (EpisodeTracker, EpisodeContext).
      drain_weights();
      while (features_reader_.take(features_msg_)) answer();
      // The detail line is formatted here, at most every status period, not per control step.
      if (const auto now = std::chrono::steady_clock::now(); now - detail_at_ >= dds::NodeStatusReporter::kPeriod) {
        detail_at_ = now;
        update_detail();
      }
      reporter_.publish_if_due();
    }
    reporter_.set_state(dds::NodeState::Stopping);
    reporter_.publish_now();
    spdlog::info("shutting down after {} commands", answered_);
  }

 private:
  void drain_weights() {
    bool changed = false;
    while (weights_reader_.take(weights_msg_)) {
      const OfferResult r = core_.offer(msgs::from_msg(weights_msg_));
      switch (r.outcome) {
        case OfferOutcome::Pending: spdlog::info("{}", r.message); break;
        case OfferOutcome::Duplicate: spdlog::debug("{}", r.message); break;
        case OfferOutcome::Withdrawn: spdlog::info("{}", r.message); break;
        case OfferOutcome::Rejected: spdlog::warn("{}", r.message); break;
      }
      changed = true;
    }
    if (changed) update_detail();
  }

  void answer() {
    const FeatureVector f = msgs::from_msg(features_msg_);
    const std::uint64_t out_of_range_before = core_.out_of_range_observations();
    const auto a = core_.step(f);
    // At most one line a second: a faulty or hostile writer could send thousands.
    if (core_.out_of_range_observations() != out_of_range_before) {
      if (const auto now = std::chrono::steady_clock::now(); now - out_of_range_warned_at_ >= std::chrono::seconds(1)) {
        out_of_range_warned_at_ = now;
        spdlog::warn("episode {} step {}: Features held a non-finite or out-of-range value, flown clamped as the camera "
                     "would ({} such samples so far)",
                     f.episode_id, f.step, core_.out_of_range_observations());
      }
    }
    if (!a) {
      if (warned_episode_ != f.episode_id) {
        warned_episode_ = f.episode_id;
        if (core_.missing()) {
          spdlog::error("{}: not answering", *core_.missing());
        } else {
          spdlog::warn("episode {}: no weights to fly (no weights file, no SnnWeights received): not answering",
                       f.episode_id);
        }
      }
      reporter_.set_state(dds::NodeState::Idle);
      reporter_.set_progress(f.episode_id, f.step);
      return;
    }
    msgs::to_msg(a->command, command_msg_);
    command_writer_.write(command_msg_);
    telemetry_writer_.write(msgs::to_msg(a->telemetry));
    ++answered_;
    reporter_.set_state(dds::NodeState::Running);
    reporter_.set_progress(f.episode_id, f.step);
  }

  void update_detail() {
    const auto& active = core_.active();
    const auto pending = core_.pending();
    std::string d = fmt::format("commands={} weights={}", answered_, active ? fmt::format("v{}", active->version) : "none");
    if (pending) d += fmt::format(" pending=v{}", pending->version);
    reporter_.set_detail(std::move(d));
  }

  dds::ShutdownSignal& shutdown_;
  dds::Participant participant_;
  dds::Reader<wire::FeaturesPubSubType> features_reader_;
  dds::Reader<wire::SnnWeightsPubSubType> weights_reader_;
  dds::Writer<wire::CommandPubSubType> command_writer_;
  dds::Writer<wire::SnnTelemetryPubSubType> telemetry_writer_;
  dds::NodeStatusReporter reporter_;
  dds::WaitSet ws_;
  SnnInference& core_;
  wire::Features features_msg_;
  std::chrono::steady_clock::time_point out_of_range_warned_at_{};
  wire::SnnWeights weights_msg_;
  wire::Command command_msg_;
  std::uint64_t answered_ = 0;
  std::optional<std::uint32_t> warned_episode_;
  std::chrono::steady_clock::time_point detail_at_{};
};

}  // namespace

int run_snn_inference_node(const ServiceOptions& options, const std::string& weights_file) {
  auto cfg = options.load_config<SnnInferenceConfig>();
  if (!weights_file.empty()) cfg.weights_file = weights_file;
  if (options.print_config_if_requested(cfg)) return 0;
  SnnInference core(cfg);
  // Before any DDS entity: a bad file is a config error (exit 2, one line).
  if (!cfg.weights_file.empty()) core.load_file(cfg.weights_file);
  dds::NodeRuntime rt = dds::make_node_runtime(options);
  if (core.has_weights()) {
    spdlog::info("flying weights file {} (version 0, model {}x{} T={}); SnnWeights swap in at episode boundaries",
                 cfg.weights_file, cfg.model.proj_hidden, cfg.model.neurons, cfg.model.internal_steps);
  } else {
    spdlog::info("no weights file: not answering until SnnWeights arrive on {} (model {}x{} T={})",
                 dds::topic_name(dds::topics::kSnnWeights.spec), cfg.model.proj_hidden, cfg.model.neurons, cfg.model.internal_steps);
  }
  SnnInferenceNode node(rt, core);
  node.run();
  return 0;
}

}  // namespace spikeservo::snn_inference
