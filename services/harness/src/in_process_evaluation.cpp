#include "spikeservo/harness/in_process_evaluation.hpp"

#include "spikeservo/common/episode_ids.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/harness/worker_threads.hpp"

#include <opencv2/imgproc.hpp>

#include <cstdio>

#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

namespace spikeservo::harness {
namespace {

using evaluator::EvalFleet;
using evaluator::EvalJob;
using evaluator::EvalRecording;

class InProcessFleet final : public EvalFleet {
 public:
  InProcessFleet(const evaluator::EvaluateOptions& o, const WorldConfig& world, const ClosedLoopConfigs& configs,
                 const SnnWeightsUpdate& weights, const std::function<bool()>& stop)
      : o_(o), task_(world.task), version_(weights.version), image_downsample_(configs.camera.image.downsample),
        stop_(stop), threads_(o.workers) {
    for (std::uint32_t i = 0; i < o.workers; ++i) {
      auto w = std::make_unique<Worker>();
      w->harness = make_worker_loop(world, configs);
      const auto offered = w->harness->snn()->offer(weights);
      if (offered.outcome == snn_inference::OfferOutcome::Rejected) throw std::runtime_error(offered.message);
      Worker* me = w.get();
      w->harness->set_frame_hook([this, me](const FeatureVector& f, const camera::CameraPipeline& camera) {
        if (me->recording && me->recording->wants_frame(f.episode_id, f.step)) me->recording->add_frame(f.step, frame(f, camera));
      });
      workers_.push_back(std::move(w));
    }
  }
  ~InProcessFleet() override { threads_.wait_all(); }
  InProcessFleet(const InProcessFleet&) = delete;
  InProcessFleet& operator=(const InProcessFleet&) = delete;

  [[nodiscard]] std::uint32_t size() const override { return static_cast<std::uint32_t>(workers_.size()); }

  void fly(std::uint32_t worker, std::size_t index, const EvalJob& job) override {
    Worker& w = *workers_[worker];
    const std::uint32_t id = ids_.next();
    w.recording.emplace(job, id, o_.steps, o_.frames_per_run);
    w.job = index;
    w.run.reset();
    const EpisodeRequest request = evaluator::evaluation_request(job, id, o_.steps, task_, version_);
    threads_.run(worker, [&w, request] {
      const EpisodeRecord rec = fly_requested(*w.harness, request);
      EvalRecording& r = *w.recording;
      for (const VehicleState& s : rec.states) r.add_state(s);
      for (const FeatureVector& f : rec.features) r.add_features(f);
      for (const VelocityCommand& c : rec.expert) r.add_command(c);
      for (const auto& a : rec.snn) {
        if (!a) continue;
        r.add_command(a->command);
        r.add_telemetry(a->telemetry);
      }
      if (r.complete(rec.status.steps_completed)) w.run = r.finish(rec.status);
    });
  }

  std::optional<Flown> next() override {
    const std::size_t worker = threads_.wait_any();
    if (stop_()) return std::nullopt;
    Worker& w = *workers_[worker];
    Flown f;
    f.worker = static_cast<std::uint32_t>(worker);
    f.job = w.job;
    f.run = std::move(w.run);
    f.frames = w.recording->take_frames();
    if (!f.run) {
      std::fprintf(stderr, "spikeservo: the %s run from pose %u has a step without an answer from both controllers "
                           "(snn_inference refused the weights?)\n",
                   std::string(to_string(w.recording->job().controller)).c_str(), w.recording->job().pose_index);
    }
    w.recording.reset();
    return f;
  }

 private:
  struct Worker {
    std::unique_ptr<InProcessHarness> harness;
    std::optional<EvalRecording> recording;  // the run in flight
    std::size_t job = 0;
    std::optional<evaluator::EvalRun> run;   // its result
  };

  // What the camera service would publish as CameraImage: the frame reduced by image.downsample.
  [[nodiscard]] cv::Mat frame(const FeatureVector& f, const camera::CameraPipeline& camera) const {
    const int k = image_downsample_;
    cv::Mat small;
    const cv::Mat& full = camera.frame();
    if (k > 1) cv::resize(full, small, cv::Size(full.cols / k, full.rows / k), 0, 0, cv::INTER_AREA);
    std::array<float, 8> corners{};
    for (std::size_t i = 0; i < 8; ++i) corners[i] = f.corners_px[i] / static_cast<float>(k);
    return evaluator::annotated_frame(k > 1 ? small : full, f.episode_id, f.step, f.visible, corners);
  }

  const evaluator::EvaluateOptions& o_;
  TaskConfig task_;
  std::uint32_t version_;
  int image_downsample_;
  std::function<bool()> stop_;
  std::vector<std::unique_ptr<Worker>> workers_;
  WorkerThreads threads_;  // after workers_: joined before they go
  EpisodeIds ids_;
};

}  // namespace

int evaluate_in_process(const evaluator::EvaluateOptions& o, const WorldConfig& world, const ClosedLoopConfigs& configs,
                        const std::function<bool()>& stop) {
  const SnnWeightsUpdate packet = evaluator::evaluation_weights(o.weights, configs.inference.model);
  InProcessFleet fleet(o, world, configs, packet, stop);
  return evaluator::evaluate(o, world.task, evaluator::eval_config_for(configs.inference.model), packet.version, fleet);
}

}  // namespace spikeservo::harness
