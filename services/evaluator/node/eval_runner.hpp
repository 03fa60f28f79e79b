#pragma once
// `spikeservo evaluate`: flies the expert and the SNN, each alone, from the same seeded initial
// poses over DDS in lockstep, records every step and writes the metrics (eval_metrics.hpp).
// Needs physics, camera, expert and snn_inference running (deploy/up.sh fly-snn, or train.sh's set).

#include "spikeservo/common/world_config.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/snn/snn_config.hpp"

#include <cstdint>
#include <filesystem>

namespace spikeservo::evaluator {

struct EvaluateOptions {
  std::filesystem::path weights;  // flown by snn_inference for every SNN run (published to it)
  std::uint32_t poses = 50;
  std::uint64_t seed = 1000;      // held-out: pose i is drawn from derive_seed(seed, 201 + 1000 i)
  std::uint32_t steps = 600;
  std::filesystem::path out = "eval";
  double connect_timeout_s = 30.0;
  double sample_grace_s = 5.0;    // after FINISHED, for the camera's and the SNN's last samples
  // CameraImage samples (rate-limited by the camera) kept from each controller's run of the first
  // pose, annotated, as out/frames/pose000_<controller>_step<k>.png for the report; 0 = none.
  std::uint32_t frames_per_run = 8;
};

// Checks the weights file first (a bad one: config error, exit 2, nothing flown). Returns 0 when
// every run was recorded completely, 3 when a service is missing or a run could not be recorded.
int run_evaluation(const EvaluateOptions& options, const WorldConfig& world, const snn::SnnModelConfig& model,
                   dds::NodeRuntime& rt);

}  // namespace spikeservo::evaluator
