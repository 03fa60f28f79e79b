#pragma once
// `spikeservo evaluate` for a policy that is not the project's SNN (a Python callable): the same
// held-out poses (evaluator::evaluation_jobs), the expert flying its runs as in the evaluation,
// the policy flying the others as the EXTERNAL source, each run recorded by the evaluation's own
// recording (EvalRecording) and scored by its metrics (summary_json). The policy's runs take the
// evaluation's slot of the controller under test: they are reported under "snn".

#include "spikeservo/env/vector_servo_env.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <limits>
#include <span>

namespace spikeservo::env {

struct PolicyEvaluationOptions {
  std::uint32_t poses = 50;
  std::uint64_t seed = 1000;  // held-out: as `spikeservo evaluate --seed`
  std::uint32_t steps = 600;
};

// What a spiking policy may report with an action: its mean hidden spike rate and spike count for
// the step (NaN rate: nothing reported, as for a policy that is not an SNN).
struct PolicyTelemetry {
  float mean_rate = std::numeric_limits<float>::quiet_NaN();
  std::uint32_t spike_count = 0;
};

// The policy's side: a run of the policy starts in environment `env` (reset its state), and the
// policy's action for each environment listed in `envs`, whose observations `obs` holds
// (envs.size() rows of obs_dim floats), into `actions_W` (3 per row) [m/s], with its telemetry.
struct PolicyCallbacks {
  std::function<void(std::size_t env)> run_started;
  std::function<void(std::span<const std::size_t> envs, std::span<const float> obs, std::span<double> actions_W,
                     std::span<PolicyTelemetry> telemetry)>
      act;
};

// Flies 2 x poses runs over `fleet`'s environments (their next seeds are not used) and returns
// the evaluation summary (evaluator::summary_json).
nlohmann::json evaluate_policy(VectorServoEnv& fleet, const PolicyEvaluationOptions& options,
                               const PolicyCallbacks& policy);

}  // namespace spikeservo::env
