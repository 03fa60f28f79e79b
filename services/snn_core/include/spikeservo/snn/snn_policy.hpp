#pragma once
// Streaming inference for the inference service: reset() at episode start, then one step() per
// control step. The model (config + weights) is immutable and shared; the policy owns only the
// membrane state (v, i) and pre-sized scratch buffers, so step() never allocates.

#include "spikeservo/snn/lif.hpp"
#include "spikeservo/snn/snn_config.hpp"
#include "spikeservo/snn/snn_params.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cstdint>
#include <memory>

namespace spikeservo::snn {

template <class S>
using ObsVec = Eigen::Matrix<S, kObsDim, 1>;
template <class S>
using CmdVec = Eigen::Matrix<S, kCmdDim, 1>;

namespace detail {
template <class S>
struct StepConstants;
}  // namespace detail

// A model: what a checkpoint holds. Construction checks shapes and finiteness; afterwards it
// never changes, so one instance can serve many policies (and be swapped between steps).
template <class S>
class SnnModel {
 public:
  // Throws std::invalid_argument if `params` does not fit `config` or holds a non-finite value.
  SnnModel(const SnnModelConfig& config, SnnParams<S> params);

  [[nodiscard]] const SnnModelConfig& config() const { return config_; }
  [[nodiscard]] const SnnParams<S>& params() const { return params_; }
  [[nodiscard]] const LifConstants<S>& lif() const { return lif_; }
  [[nodiscard]] const CmdVec<S>& v_max_mps() const { return v_max_; }
  [[nodiscard]] S layer_norm_eps() const { return eps_; }
  [[nodiscard]] S output_decay() const { return output_decay_; }
  [[nodiscard]] int output_stages() const { return config_.output_stages; }
  [[nodiscard]] const CmdVec<S>& command_limit_mps() const { return command_limit_; }
  [[nodiscard]] detail::StepConstants<S> step_constants() const {
    return {params_, lif_, v_max_, eps_, output_decay_, config_.output_stages};
  }

 private:
  SnnModelConfig config_;
  SnnParams<S> params_;
  LifConstants<S> lif_;
  CmdVec<S> v_max_;
  S eps_;
  S output_decay_;
  CmdVec<S> command_limit_;
};

template <class S>
struct SnnStep {
  CmdVec<S> v_cmd_mps = CmdVec<S>::Zero();  // [vx, vy, vz], |v_j| <= v_max_j and <= command_limit_j (if > 0)
  std::uint32_t spikes = 0;                  // hidden spikes in this control step (all T internal steps)
  S rate = 0;                                // spikes / (T * neurons), in [0, 1]
};

// What carries from one control step to the next: the LIF layer's state and, with a leaky output
// (model.output_decay > 0), the last command.
template <class S>
struct SnnState {
  Eigen::Matrix<S, Eigen::Dynamic, 1> v;  // membrane potential
  Eigen::Matrix<S, Eigen::Dynamic, 1> i;  // synaptic current
  // The leaky output's stages (column k: stage k's previous output; the last used one is the
  // command of the previous step).
  Eigen::Matrix<S, kCmdDim, kMaxOutputStages> output = Eigen::Matrix<S, kCmdDim, kMaxOutputStages>::Zero();
};

namespace detail {
// `stages` low-passes in series, y_k,t = d y_k,t-1 + (1 - d) y_k-1,t with y_0,t = raw; out = the
// last stage. d = 0 passes raw through bit-exactly (the paper's readout).
template <class S>
void leaky_output(S decay, int stages, const S* raw, Eigen::Matrix<S, kCmdDim, kMaxOutputStages>& state, S* out) {
  for (int j = 0; j < kCmdDim; ++j) {
    S x = raw[j];
    if (decay != S(0)) {
      for (int k = 0; k < stages; ++k) x = state(j, k) = decay * state(j, k) + (S(1) - decay) * x;
    }
    out[j] = x;
  }
}

// Work space of one untaped control step (detail/untaped_step.hpp), sized once (resize) so that
// the step never allocates.
template <class S>
struct StepScratch {
  Eigen::Matrix<S, Eigen::Dynamic, 1> a1, nrm, y, h, x, rbar;
  void resize(const SnnModelConfig& m) {
    a1.resize(m.proj_hidden);
    nrm.resize(m.proj_hidden);
    y.resize(m.proj_hidden);
    h.resize(m.proj_hidden);
    x.resize(m.neurons);
    rbar.setZero(m.neurons);
  }
};

// The constants of a model that one step reads.
template <class S>
struct StepConstants {
  const SnnParams<S>& params;
  const LifConstants<S>& lif;
  const CmdVec<S>& v_max_mps;
  S layer_norm_eps;
  S output_decay;
  int output_stages;
};

// The flown command clipped to +-limit_j on each axis whose limit is > 0 (model.command_limit_mps).
template <class S>
void limit_command(const CmdVec<S>& limit, S* cmd) {
  for (int j = 0; j < kCmdDim; ++j) {
    if (limit[j] > S(0)) cmd[j] = std::clamp(cmd[j], -limit[j], limit[j]);
  }
}
}  // namespace detail

template <class S>
class SnnPolicy {
 public:
  explicit SnnPolicy(std::shared_ptr<const SnnModel<S>> model);

  // Episode start: v = v_leak, i = 0 (Norse's initial state), and the output integrator at 0.
  void reset();
  // One control step from observation o. Allocation-free. The first step after reset() first
  // primes the state on o for model.prime_steps steps (detail::prime).
  SnnStep<S> step(const ObsVec<S>& o);

  // Swaps the weights between steps. The state is kept if the new model has the same layer
  // sizes and output stages, and reset otherwise.
  void set_model(std::shared_ptr<const SnnModel<S>> model);

  [[nodiscard]] const SnnModel<S>& model() const { return *model_; }
  [[nodiscard]] const SnnState<S>& state() const { return state_; }
  // The hidden rate vector rbar of the last step (input to the readout).
  [[nodiscard]] const Eigen::Matrix<S, Eigen::Dynamic, 1>& rates() const { return scratch_.rbar; }

 private:
  void size_buffers();

  std::shared_ptr<const SnnModel<S>> model_;
  SnnState<S> state_;
  bool primed_ = false;  // the episode's first step has primed the state
  detail::StepScratch<S> scratch_;
};

extern template class SnnModel<float>;
extern template class SnnModel<double>;
extern template class SnnPolicy<float>;
extern template class SnnPolicy<double>;

}  // namespace spikeservo::snn
