#pragma once
// Configuration of the rate-decoded LIF policy and its training. Every default is the seed
// paper's (sections 2.2-2.4) or PyTorch/Norse's where the paper is silent; docs/snn.md cites each.

#include "spikeservo/common/config.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>

namespace spikeservo::snn {

// The observation o = [q, dx, dy, s, gx, gy] (seed paper eq. 1) and the command [vx, vy, vz]
// are fixed by the camera and physics interfaces, so their sizes are not configurable.
inline constexpr int kObsDim = 6;
inline constexpr int kCmdDim = 3;
// Upper bound of model.output_stages (fixed-size filter state: no allocation per step).
inline constexpr int kMaxOutputStages = 4;
// Upper bound of model.prime_steps: 1000 control steps (40 s at 25 Hz) is far beyond any settling.
inline constexpr int kMaxPrimeSteps = 1000;

struct SnnModelConfig {
  int proj_hidden = 64;          // fc1 outputs = LayerNorm width (this project's choice)
  int neurons = 128;             // LIF layer width (paper 2.2)
  double layer_norm_eps = 1e-5;  // torch.nn.LayerNorm default
  int internal_steps = 8;        // T, LIF steps per control step (paper 2.2)
  double dt_s = 0.001;           // Norse's default integration step
  double tau_mem_inv_per_s = 10.0;  // paper 2.2
  double tau_syn_inv_per_s = 5.0;   // paper 2.2
  // Membrane quantities are in Norse's dimensionless units.
  double v_th = 0.3;             // paper 2.2 (Norse's default is 1.0)
  double v_leak = 0.0;           // Norse default
  double v_reset = 0.0;          // Norse default
  double surrogate_alpha = 100.0;  // SuperSpike sharpness, Norse's default alpha
  Eigen::Vector3d v_max_mps{0.35, 0.35, 0.25};  // readout bound (paper 2.1, eq. 7)
  // Leaky output: `output_stages` first-order low-passes in series, each y_t = d y_{t-1} + (1 - d) x_t
  // per control step, the first fed with vmax tanh(u_t). The paper's readout is memoryless (d = 0);
  // the filter averages the spike-count quantisation of a T = 8 window, which the jerk target
  // needs (docs/snn.md, "Leaky output").
  // This project's default; deploy/config flies 3 x 0.75 (docs/results.md compares the settings tried).
  double output_decay = 0.8;
  int output_stages = 1;
  // The flown command is clipped to +-command_limit_mps per axis after the leaky output; 0 on an
  // axis: no clip (the readout bound v_max is the only one, as in the paper). With v_max above the
  // expert's limit, the labels at that limit are no longer deep in tanh's saturation while the
  // command still never exceeds it. Training fits the unclipped command (docs/snn.md).
  Eigen::Vector3d command_limit_mps{0.0, 0.0, 0.0};
  // Control steps run on an episode's first observation before its first command, their commands
  // discarded, so that the LIF state and the output stages start where that observation leads
  // them rather than from rest (the vehicle hovers at its start pose meanwhile). 0: from rest, as
  // the paper (and Norse's initial state). In training the primed state is a constant of the
  // graph, as at a truncation boundary (docs/snn.md, "Primed start").
  int prime_steps = 0;

  template <class V>
  void visit(V& v) {
    v("proj_hidden", proj_hidden);
    v("neurons", neurons);
    v("layer_norm_eps", layer_norm_eps);
    v("internal_steps", internal_steps);
    v("dt_s", dt_s);
    v("tau_mem_inv_per_s", tau_mem_inv_per_s);
    v("tau_syn_inv_per_s", tau_syn_inv_per_s);
    v("v_th", v_th);
    v("v_leak", v_leak);
    v("v_reset", v_reset);
    v("surrogate_alpha", surrogate_alpha);
    v("v_max_mps", v_max_mps);
    v("output_decay", output_decay);
    v("output_stages", output_stages);
    v("command_limit_mps", command_limit_mps);
    v("prime_steps", prime_steps);
  }
  void validate(const config::Checker& at) const;
};

// The episode loss L = bc_weight L_bc + jerk_weight L_jerk + rate_weight L_rate (paper eq. 9-12).
struct SnnLossConfig {
  int warmup_max_steps = 50;     // N_w = min(warmup_max_steps, floor(warmup_fraction T_ep))
  double warmup_fraction = 0.3;  // paper 2.3
  Eigen::Vector3d bc_axis_weights{1.0, 6.0, 3.0};  // w (paper eq. 10)
  double rate_low = 0.05;        // paper eq. 12
  double rate_high = 0.18;
  // "episode": the band applies to rbar averaged over the episode (paper eq. 12); "step": to each
  // control step's rbar, averaged over the steps (what the evaluator's in-band fraction judges).
  std::string rate_penalty = "episode";
  double bc_weight = 1.0;        // lambda_bc (paper 2.4)
  double jerk_weight = 0.02;     // lambda_jerk
  double rate_weight = 0.01;     // lambda_rate

  template <class V>
  void visit(V& v) {
    v("warmup_max_steps", warmup_max_steps);
    v("warmup_fraction", warmup_fraction);
    v("bc_axis_weights", bc_axis_weights);
    v("rate_low", rate_low);
    v("rate_high", rate_high);
    v("rate_penalty", rate_penalty);
    v("bc_weight", bc_weight);
    v("jerk_weight", jerk_weight);
    v("rate_weight", rate_weight);
  }
  void validate(const config::Checker& at) const;
};

// torch.optim.Adam semantics: weight decay is L2 added to the gradient, not AdamW's decoupled decay.
struct AdamConfig {
  double lr = 1e-4;              // paper 2.3
  double beta1 = 0.9;            // torch default
  double beta2 = 0.999;          // torch default
  double eps = 1e-8;             // torch default
  double weight_decay = 1e-6;    // paper 2.3
  // Learning-rate decay over the trained episodes (one Adam update each; a dropped attempt is not
  // one): lr until lr_decay_start_episode, then a half cosine down to lr_final (<= lr) over
  // lr_decay_episodes (the shape of torch's CosineAnnealingLR with T_max = lr_decay_episodes,
  // eta_min = lr_final), then lr_final. lr_decay_episodes 0 = a constant lr, as the paper trains.
  int lr_decay_start_episode = 0;
  int lr_decay_episodes = 0;
  double lr_final = 1e-5;

  // The rate of the update after `episodes_done` updates.
  [[nodiscard]] double learning_rate(std::uint64_t episodes_done) const;

  template <class V>
  void visit(V& v) {
    v("lr", lr);
    v("beta1", beta1);
    v("beta2", beta2);
    v("eps", eps);
    v("weight_decay", weight_decay);
    v("lr_decay_start_episode", lr_decay_start_episode);
    v("lr_decay_episodes", lr_decay_episodes);
    v("lr_final", lr_final);
  }
  void validate(const config::Checker& at) const;
};

struct SnnTrainingConfig {
  // The state entering control step t is detached when t is a positive multiple of this
  // (paper Algorithm 1, line 12); 0 = never truncate.
  int truncation_steps = 20;
  SnnLossConfig loss;
  AdamConfig optimiser;

  template <class V>
  void visit(V& v) {
    v("truncation_steps", truncation_steps);
    v("loss", loss);
    v("optimiser", optimiser);
  }
  void validate(const config::Checker& at) const;
};

struct SnnConfig {
  SnnModelConfig model;
  SnnTrainingConfig training;

  template <class V>
  void visit(V& v) {
    v("model", model);
    v("training", training);
  }
  void validate(const config::Checker& at) const;
};

// The first key whose value differs between two model configs ("v_th: 0.3 vs 0.5"), if any.
std::optional<std::string> first_difference(const SnnModelConfig& a, const SnnModelConfig& b);

}  // namespace spikeservo::snn
