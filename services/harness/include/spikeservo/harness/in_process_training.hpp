#pragma once
// Training with no DDS (`spikeservo train --in-process`): the learner's core drives N worker sets
// (config `workers`), each a whole closed loop in one InProcessHarness (physics, camera, expert,
// snn_inference's core), each on its own thread. The learner keeps its rules (plans by index,
// results trained in index order, DAgger episodes pinned to a version by index; snn_learner.hpp),
// so the run is bit-identical to the multi-process one with the same settings and N: the same
// weights tensors, the same trained episodes (seed, pinned version, losses, final error) in
// train_log.jsonl, the same run directory layout. Episode ids, worker names and time fields are
// transport's, and in process no sample is late (no re-run attempt, no missed deadline).

#include "spikeservo/common/episode_ids.hpp"
#include "spikeservo/common/world_config.hpp"
#include "spikeservo/harness/closed_loop_configs.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/harness/worker_threads.hpp"
#include "spikeservo/snn_learner/snn_learner.hpp"

#include <functional>
#include <memory>
#include <vector>

namespace spikeservo::harness {

class InProcessTraining {
 public:
  // `learner` has started fresh or resumed; `world` and `configs` outlive this.
  InProcessTraining(learner::SnnLearner& learner, const WorldConfig& world, const ClosedLoopConfigs& configs);
  ~InProcessTraining();  // waits for the episodes in flight
  InProcessTraining(const InProcessTraining&) = delete;
  InProcessTraining& operator=(const InProcessTraining&) = delete;

  // Trains to the end of the run, calling `handled` after each episode trained or skipped. When
  // `stop` returns true (it is asked whenever an episode ends) no further episode starts; those
  // in flight finish and are not trained, and the run stays resumable from its last checkpoint,
  // as after a stopped snn_learner. Returns whether the run is done. A worker's exception
  // (physics rejecting a plan, weights snn_inference refuses) stops the run and is rethrown.
  bool run(const std::function<bool()>& stop, const std::function<void(const learner::EpisodeRecord&)>& handled);

 private:
  struct Worker;

  void start(std::size_t worker, const learner::Assignment& a);
  void deliver(const SnnWeightsUpdate& w);

  learner::SnnLearner& learner_;
  std::vector<std::unique_ptr<Worker>> workers_;
  WorkerThreads threads_;  // declared after workers_: joined before their harnesses go
  EpisodeIds ids_;
};

}  // namespace spikeservo::harness
