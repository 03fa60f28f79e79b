#include "spikeservo/harness/in_process_training.hpp"

#include "spikeservo/common/worker_namespace.hpp"

#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

namespace spikeservo::harness {

struct InProcessTraining::Worker {
  std::string name;  // as the DDS workers' namespaces: none for one worker, else w1..wN
  std::unique_ptr<InProcessHarness> harness;
  std::vector<SnnWeightsUpdate> pending;  // published since its last episode; offered before its next
  std::optional<learner::Attempt> attempt;  // in flight, then flown
};

InProcessTraining::InProcessTraining(learner::SnnLearner& learner, const WorldConfig& world,
                                     const ClosedLoopConfigs& configs)
    : learner_(learner), threads_(learner.config().workers) {
  const std::uint32_t n = learner.config().workers;
  for (std::uint32_t i = 0; i < n; ++i) {
    auto w = std::make_unique<Worker>();
    w->name = worker_namespace(i, n);
    w->harness = make_worker_loop(world, configs);
    workers_.push_back(std::move(w));
  }
}

InProcessTraining::~InProcessTraining() { threads_.wait_all(); }

void InProcessTraining::deliver(const SnnWeightsUpdate& weights) {
  for (auto& w : workers_) w->pending.push_back(weights);
}

bool InProcessTraining::run(const std::function<bool()>& stop,
                            const std::function<void(const learner::EpisodeRecord&)>& handled) {
  for (const SnnWeightsUpdate& w : learner_.announcements()) deliver(w);
  bool stopping = false;
  std::size_t in_flight = 0;
  while (!learner_.done()) {
    stopping = stopping || stop();
    for (std::size_t i = 0; i < workers_.size() && !stopping; ++i) {
      if (threads_.busy(i)) continue;
      const auto a = learner_.next_assignment();
      if (!a) break;
      start(i, *a);
      ++in_flight;
    }
    if (in_flight == 0) {
      if (stopping) break;
      throw std::logic_error("in-process training: no episode to fly and none in flight before the run is done");
    }
    Worker& w = *workers_[threads_.wait_any()];
    --in_flight;
    learner::Attempt flown = std::move(*w.attempt);
    w.attempt.reset();
    if (stopping) continue;  // not trained: a resumed run flies it again
    learner_.attempt_finished(std::move(flown));
    learner_.train_ready([&](const SnnWeightsUpdate& u) { deliver(u); }, handled);
  }
  threads_.wait_all();
  return learner_.done();
}

void InProcessTraining::start(std::size_t worker, const learner::Assignment& a) {
  Worker& w = *workers_[worker];
  learner::Attempt& at = w.attempt.emplace();
  at.index = a.index;
  at.episode_id = ids_.next();
  at.weights_version = a.weights_version;
  at.worker = w.name;
  at.recorder = learner::EpisodeRecorder(learner_.config().curriculum.end_steps);
  const learner::EpisodePlan& plan = learner_.plan_at(a.index);
  at.recorder.begin(at.episode_id, plan.num_steps);
  EpisodeRequest request = plan.request(at.episode_id);
  request.snn_weights_version = a.weights_version;
  // On the worker's thread: the weights first, then the episode, recorded as the learner's
  // recorder records it from the topics.
  threads_.run(worker, [&w, request, weights = std::exchange(w.pending, {})] {
    snn_inference::SnnInference& snn = *w.harness->snn();
    for (const SnnWeightsUpdate& u : weights) {
      const auto r = snn.offer(u);
      if (r.outcome == snn_inference::OfferOutcome::Rejected) throw std::runtime_error(r.message);
    }
    const auto t0 = std::chrono::steady_clock::now();
    EpisodeRecord rec = fly_requested(*w.harness, request);
    rec.status.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    learner::Attempt& flying = *w.attempt;
    for (const FeatureVector& f : rec.features) flying.recorder.add_features(f);
    for (const VelocityCommand& c : rec.expert) flying.recorder.add_command(c);
    flying.status = rec.status;
  });
}

}  // namespace spikeservo::harness
