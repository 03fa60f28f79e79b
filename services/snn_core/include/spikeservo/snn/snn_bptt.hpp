#pragma once
// Training-side forward and backward pass over one episode: the forward pass records what the
// backward pass needs (v_dec of every internal step, the LayerNorm intermediates, the rates), and
// the backward pass is exact backpropagation through time, by hand, across internal and control
// steps, with the SuperSpike surrogate for dz/dv_dec and truncation every `truncation_steps`
// control steps (the state is kept, only its gradient is cut).
//
// Episode buffers grow to the longest episode seen (or reserve()) and are reused, so a learner
// running episodes of bounded length allocates only in its first episode.

#include "spikeservo/snn/lif.hpp"
#include "spikeservo/snn/snn_config.hpp"
#include "spikeservo/snn/snn_params.hpp"
#include "spikeservo/snn/snn_policy.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace spikeservo::snn {

// The episode loss and its terms (paper eq. 9-12), for logging.
template <class S>
struct SnnLoss {
  S total = 0;  // bc_weight * bc + jerk_weight * jerk + rate_weight * rate
  S bc = 0;     // axis-weighted behavioural cloning over t >= N_w
  S jerk = 0;   // mean squared second difference of the command over the whole episode
  S rate = 0;   // range penalty on rbar
  S rbar = 0;   // mean hidden spike rate over t >= N_w and all neurons
  std::size_t steps = 0;         // T_ep
  std::size_t warmup_steps = 0;  // N_w
};

// N_w = min(warmup_max_steps, floor(warmup_fraction * T_ep)).
std::size_t warmup_steps(const SnnLossConfig& loss, std::size_t episode_steps);

template <class S>
class SnnBptt {
 public:
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  using ObsSeq = Eigen::Matrix<S, kObsDim, Eigen::Dynamic>;  // one observation per column
  using CmdSeq = Eigen::Matrix<S, kCmdDim, Eigen::Dynamic>;  // one command per column

  SnnBptt(const SnnModelConfig& model, const SnnTrainingConfig& training);

  // Sizes the episode buffers for episodes of up to `max_steps` control steps.
  void reserve(Eigen::Index max_steps);

  // Streaming forward: begin_episode() resets the state (v = v_leak, i = 0); each step() runs and
  // records one control step, the first after priming on its observation (model.prime_steps).
  // `params` must stay alive and unchanged until backward() returns.
  void begin_episode(const SnnParams<S>& params);
  SnnStep<S> step(const ObsVec<S>& o);
  // The whole episode at once (begin_episode + step per column).
  void forward(const SnnParams<S>& params, const Eigen::Ref<const ObsSeq>& obs);

  [[nodiscard]] Eigen::Index steps() const { return steps_; }
  // Recorded outputs of the last forward pass, one column per control step.
  [[nodiscard]] auto commands() const { return cmd_.leftCols(steps_); }
  [[nodiscard]] auto rates() const { return rbar_.leftCols(steps_); }
  [[nodiscard]] std::uint32_t spikes(Eigen::Index t) const { return spikes_[static_cast<std::size_t>(t)]; }
  [[nodiscard]] const SnnState<S>& state() const { return state_; }
  // v_dec of every internal step (neurons x steps() * T; column t * T + k), before the reset.
  [[nodiscard]] auto membrane_before_reset() const { return vd_.leftCols(steps_ * lif_.steps); }

  // The loss of the recorded episode against expert commands (3 x steps()).
  [[nodiscard]] SnnLoss<S> loss(const Eigen::Ref<const CmdSeq>& targets);
  // The loss and its exact (surrogate) gradient for every parameter, written to `grad` (resized).
  SnnLoss<S> backward(const Eigen::Ref<const CmdSeq>& targets, SnnParams<S>& grad);

  // dL/dx_t from the last backward(): the gradient reaching the LIF input current of each control
  // step (neurons x steps). Truncation makes it exactly zero before a cut for losses after it.
  [[nodiscard]] auto input_current_gradient() const { return gx_.leftCols(steps_); }
  // The state entering each truncation boundary t = k * truncation_steps (k = 1, 2, ...) of the
  // last forward pass.
  [[nodiscard]] std::span<const SnnState<S>> boundary_states() const { return {boundary_states_.data(), boundary_count_}; }

  // Gradient verification only (see SpikeForward): the forward nonlinearity becomes
  // offset + u / (1 + alpha |u|). Never use it for a policy that flies.
  void set_spike_forward(SpikeForward forward, S smooth_offset = S(0.5));
  // Gradient verification only: forward passes replace the state entering truncation boundary k
  // with pinned[k - 1]. A truncated gradient is the exact gradient of that function when the pins
  // are the unperturbed run's boundary_states(), which finite differences can then check. Empty:
  // no pinning.
  void pin_boundary_states(std::vector<SnnState<S>> pinned) { pinned_ = std::move(pinned); }
  // The state entering step 0 of the last forward pass: the rest state, or the primed one
  // (model.prime_steps). Gradient verification only: pin_primed_state replaces the primed state
  // with `pinned` (the unperturbed run's primed_state()), as pin_boundary_states does at the cuts.
  [[nodiscard]] const SnnState<S>& primed_state() const { return primed_state_; }
  void pin_primed_state(std::optional<SnnState<S>> pinned) { pinned_primed_ = std::move(pinned); }
  // min |v_dec - v_th| over the recorded episode: how close it came to the threshold's kink.
  [[nodiscard]] S min_threshold_margin() const;

 private:
  template <class F>
  decltype(auto) with_spike(F&& f) const {
    if (spike_forward_ == SpikeForward::Smooth) return f(detail::SmoothSpike<S>{lif_.alpha, smooth_offset_});
    return f(detail::HeavisideSpike<S>{});
  }
  void ensure_capacity(Eigen::Index steps);
  SnnLoss<S> compute_loss(const Eigen::Ref<const CmdSeq>& targets, bool with_grad);

  SnnModelConfig model_;
  SnnTrainingConfig training_;
  LifConstants<S> lif_;
  CmdVec<S> v_max_;
  S eps_;
  S output_decay_;
  SpikeForward spike_forward_ = SpikeForward::Heaviside;
  S smooth_offset_ = S(0.5);

  const SnnParams<S>* params_ = nullptr;
  SnnState<S> state_;
  Eigen::Index steps_ = 0;
  Eigen::Index capacity_ = 0;

  // Tape, one column per control step (vd_: T columns per control step).
  ObsSeq obs_;
  Mat nrm_, y_, h_;
  Vec inv_std_;
  Mat vd_;
  Mat rbar_;
  CmdSeq tanh_, cmd_;
  std::vector<std::uint32_t> spikes_;
  std::vector<SnnState<S>> boundary_states_, pinned_;  // boundary_states_: only the first boundary_count_ are valid
  std::size_t boundary_count_ = 0;
  SnnState<S> primed_state_;
  std::optional<SnnState<S>> pinned_primed_;
  detail::StepScratch<S> prime_scratch_;
  Vec a1_, x_;

  // Backward work space.
  CmdSeq dcmd_, du_;
  Mat drbar_, gx_, gh_, sig_;
  Vec gv_, gi_;
  Vec rate_grad_;  // d(rate_weight * L_rate) / d(rbar_{t,n}) of every neuron n, for t >= N_w
};

extern template class SnnBptt<float>;
extern template class SnnBptt<double>;

}  // namespace spikeservo::snn
