#pragma once
// Evaluation metrics: what one controller's flight from one initial pose scores, and the
// aggregates over poses. DDS-free: the recorder (node/eval_runner.cpp) fills EvalRun from the
// State, Features, Command and SnnTelemetry streams; everything here is a pure function of it.

#include "spikeservo/common/types.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace spikeservo::evaluator {

// One control step k as recorded: State(k) and what answered it.
struct EvalStep {
  std::uint32_t step = 0;
  double t_s = 0.0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  CommandSource active = CommandSource::None;
  bool watchdog = false;  // State(k) says step k-1 ran on the watchdog
  std::optional<Eigen::Vector3d> expert_v_W;  // Command(k) from the expert [m/s]
  std::optional<Eigen::Vector3d> snn_v_W;     // Command(k) from snn_inference [m/s]
  std::optional<std::array<float, 6>> o;      // Features(k): q, dx, dy, s, gx, gy
  bool visible = false;
  std::optional<float> rate;            // SnnTelemetry(k).mean_rate
  std::uint32_t spikes = 0;             // SnnTelemetry(k).spike_count
  std::uint32_t weights_version = 0;    // SnnTelemetry(k).weights_version
};

struct EvalRun {
  std::uint32_t pose_index = 0;
  std::uint64_t seed = 0;
  CommandSource controller = CommandSource::Expert;
  Eigen::Vector3d p0_W = Eigen::Vector3d::Zero();
  EpisodeStatus status;
  std::vector<EvalStep> steps;  // 0 .. steps_completed-1
};

// Energies per operation, 45 nm CMOS at 0.9 V (Horowitz, "Computing's energy problem", ISSCC
// 2014): 32-bit float multiply 3.7 pJ + add 0.9 pJ = one MAC 4.6 pJ; an accumulate 0.9 pJ.
struct EnergyModel {
  double mac_pj = 4.6;
  double accumulate_pj = 0.9;
  // Per LIF update (two multiply-adds for the current and the membrane, a compare): ~2 MACs.
  double lif_update_pj = 9.2;
};

// Layer sizes of the policy (and of the dense ANN it is compared against).
struct NetworkSize {
  int obs = 6;
  int proj_hidden = 64;
  int neurons = 128;
  int internal_steps = 8;
  int cmd = 3;
  int leaky_stages = 0;  // leaky output stages (0: none): two multiply-adds per stage, command component and step
};

// The quality targets on held-out poses (the seed paper shows only plots; these make its claims
// measurable). summary.json judges each one.
struct QualityTargets {
  double min_snn_success = 0.95;
  double min_expert_success = 1.0;
  double axis_error_ratio = 2.0;     // SNN median |final error| per axis <= ratio x expert's + slack
  double axis_error_slack_m = 0.02;
  // Tracking: from this step on, the SNN's mean error curve stays within ratio x the expert's +
  // slack at every step. The slack is the per-axis target's: the expert sits a few millimetres
  // from p*, and a bare ratio to a 4 mm curve would judge millimetres of noise. The bare ratio
  // (the earlier definition) is still reported beside it.
  std::uint32_t tracking_from_step = 300;
  double tracking_ratio = 1.5;
  double tracking_slack_m = 0.02;
  double min_rate_in_band = 0.95;    // mean over runs of the in-band fraction after the warm-up
  double jerk_ratio = 2.0;           // SNN mean jerk <= ratio x expert's
  double time_to_radius_ratio = 1.2; // SNN median time to first within the radius <= ratio x expert's
};

struct EvalConfig {
  double success_radius_m = 0.10;  // success: final error below this, and no crash
  double rate_low = 0.05;          // seed paper eq. 12's band
  double rate_high = 0.18;
  std::uint32_t rate_warmup_steps = 50;  // the loss's N_w cap: the band is judged after it
  EnergyModel energy;
  NetworkSize network;
  QualityTargets targets;
};

struct RunMetrics {
  bool success = false;
  bool crashed = false;
  std::string outcome;
  double final_error_m = 0.0;
  Eigen::Vector3d final_error_W = Eigen::Vector3d::Zero();  // p_final - p*
  std::optional<double> time_to_radius_s;  // first time within success_radius_m
  std::vector<double> error_m;             // ||p_k - p*|| for every recorded step
  double jerk_mean_mps = 0.0;  // ||v_k - 2 v_{k-1} + v_{k-2}|| of the flying controller's commands
  double jerk_max_mps = 0.0;
  std::optional<double> mean_rate;  // over steps with telemetry (SNN runs)
  std::optional<double> rate_in_band_fraction;  // of steps after the warm-up
  double marker_lost_fraction = 0.0;
  std::optional<double> sops_per_step;        // readout accumulates: cmd x spikes
  std::optional<double> snn_energy_nj_per_step;
  double ann_energy_nj_per_step = 0.0;        // the same-size dense ANN
  std::uint32_t missing_samples = 0;          // steps without the flying controller's command or Features
};

RunMetrics compute_metrics(const EvalRun& run, const Eigen::Vector3d& target_W, const EvalConfig& cfg);

struct Stat {
  double mean = 0, median = 0, p95 = 0;
  std::size_t n = 0;
};
Stat stat_of(std::vector<double> values);

// The mean of error_m over one controller's runs at each step (runs that ended earlier, e.g. by a
// crash, drop out of the mean from their last step on).
std::vector<double> mean_error_curve(const std::vector<EvalRun>& runs, const std::vector<RunMetrics>& metrics,
                                     CommandSource controller);

// summary.json: per controller the aggregates, every run's metrics, the tracking comparison
// ("tracking") and the verdict on each quality target ("targets").
nlohmann::json summary_json(const std::vector<EvalRun>& runs, const std::vector<RunMetrics>& metrics,
                            const EvalConfig& cfg);
// summary.md: the SNN-versus-expert table.
std::string summary_markdown(const nlohmann::json& summary);

}  // namespace spikeservo::evaluator
