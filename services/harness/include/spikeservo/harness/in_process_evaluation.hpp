#pragma once
// `spikeservo evaluate --in-process`: the evaluation (evaluator/evaluation.hpp) flown by N whole
// closed loops in this process, one thread each, no DDS. Its recorded runs are those of the
// multi-process evaluation with the same weights, poses and configs, byte for byte; its frames
// are the camera's own frames at the steps the report wants (over DDS, the rate-limited
// CameraImage samples nearest them).

#include "spikeservo/common/world_config.hpp"
#include "spikeservo/evaluator/evaluation.hpp"
#include "spikeservo/harness/closed_loop_configs.hpp"

#include <functional>

namespace spikeservo::harness {

// As run_evaluation over DDS: a bad weights file is a config::ConfigError before anything flies;
// returns 0 when every run was recorded, 3 when one could not be or `stop` said so.
int evaluate_in_process(const evaluator::EvaluateOptions& options, const WorldConfig& world,
                        const ClosedLoopConfigs& configs, const std::function<bool()>& stop);

}  // namespace spikeservo::harness
