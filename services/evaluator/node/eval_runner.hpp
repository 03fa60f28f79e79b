#pragma once
// `spikeservo evaluate` over DDS: the evaluation (evaluation.hpp) flown by N worker sets in
// lockstep, each run recorded from its worker's topics. Needs physics, camera, expert and
// snn_inference running in each worker (deploy/up.sh fly-snn for one; up.sh --workers N).

#include "spikeservo/common/world_config.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/evaluator/evaluation.hpp"
#include "spikeservo/snn/snn_config.hpp"

namespace spikeservo::evaluator {

// Checks the weights file first (a bad one: config error, exit 2, nothing flown). Returns 0 when
// every run was recorded completely, 3 when a service is missing or a run could not be recorded.
int run_evaluation(const EvaluateOptions& options, const WorldConfig& world, const snn::SnnModelConfig& model,
                   dds::NodeRuntime& rt);

}  // namespace spikeservo::evaluator
