#include "spikeservo/env/policy_evaluation.hpp"

#include "spikeservo/evaluator/eval_metrics.hpp"
#include "spikeservo/evaluator/eval_recording.hpp"
#include "spikeservo/evaluator/evaluation.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>
#include <vector>

namespace spikeservo::env {

nlohmann::json evaluate_policy(VectorServoEnv& fleet, const PolicyEvaluationOptions& o, const PolicyCallbacks& policy) {
  if (o.poses == 0 || o.steps == 0) throw std::invalid_argument("evaluate_policy needs poses >= 1 and steps >= 1");
  const EnvSetup& setup = fleet.env(0).setup();
  const TaskConfig& task = setup.world.task;
  const std::vector<evaluator::EvalJob> jobs = evaluator::evaluation_jobs(o.poses, o.seed, task);
  const std::size_t n = fleet.size();
  const std::size_t dim = setup.obs_dim();
  std::vector<evaluator::EvalRun> runs(jobs.size());
  std::vector<std::size_t> job_of(n);
  std::vector<std::size_t> asking;
  std::vector<float> obs;
  std::vector<double> actions;
  std::vector<PolicyTelemetry> telemetry;
  std::vector<std::optional<Eigen::Vector3d>> action_of(n);
  for (std::size_t first = 0; first < jobs.size(); first += n) {
    const std::size_t batch = std::min(n, jobs.size() - first);
    for (std::size_t i = 0; i < batch; ++i) {
      const evaluator::EvalJob& job = jobs[first + i];
      job_of[i] = first + i;
      EpisodeRequest r = evaluator::evaluation_request(job, static_cast<std::uint32_t>(first + i + 1), o.steps, task, 0);
      if (job.controller != CommandSource::Expert) r.source = CommandSource::External;
      ServoEnv& e = fleet.env(i);
      e.record_next(job, o.steps);
      e.reset_to(r);
      if (job.controller != CommandSource::Expert && policy.run_started) policy.run_started(i);
    }
    for (;;) {
      asking.clear();
      obs.clear();
      bool any_open = false;
      for (std::size_t i = 0; i < batch; ++i) {
        ServoEnv& e = fleet.env(i);
        action_of[i].reset();
        if (!e.episode_open()) continue;
        any_open = true;
        if (jobs[job_of[i]].controller == CommandSource::Expert) continue;
        asking.push_back(i);
        obs.insert(obs.end(), e.last().obs.begin(), e.last().obs.begin() + static_cast<std::ptrdiff_t>(dim));
      }
      if (!any_open) break;
      if (!asking.empty()) {
        actions.assign(3 * asking.size(), 0.0);
        telemetry.assign(asking.size(), PolicyTelemetry{});
        policy.act(asking, obs, actions, telemetry);
        for (std::size_t k = 0; k < asking.size(); ++k) {
          const Eigen::Vector3d a(actions[3 * k], actions[3 * k + 1], actions[3 * k + 2]);
          if (!a.allFinite()) throw std::invalid_argument(fmt::format("the policy returned a non-finite action for pose {}",
                                                                      jobs[job_of[asking[k]]].pose_index));
          action_of[asking[k]] = a;
          if (std::isfinite(telemetry[k].mean_rate)) {
            fleet.env(asking[k]).record_telemetry(telemetry[k].mean_rate, telemetry[k].spike_count);
          }
        }
      }
      fleet.for_each([&](std::size_t i) {
        if (i < batch && fleet.env(i).episode_open()) fleet.env(i).step(action_of[i]);
      });
    }
    for (std::size_t i = 0; i < batch; ++i) {
      auto run = fleet.env(i).take_run();
      if (!run) throw std::logic_error("evaluate_policy: a run ended without its recording");
      runs[job_of[i]] = std::move(*run);
    }
  }
  const evaluator::EvalConfig cfg = evaluator::eval_config_for(setup.services.inference.model);
  std::vector<evaluator::RunMetrics> metrics;
  metrics.reserve(runs.size());
  for (const auto& r : runs) metrics.push_back(evaluator::compute_metrics(r, task.target_W, cfg));
  return evaluator::summary_json(runs, metrics, cfg);
}

}  // namespace spikeservo::env
