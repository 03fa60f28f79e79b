#pragma once
// One control step with no tape: what the streaming policy flies and what primes the state at an
// episode's start (model.prime_steps), in the streaming policy and the training forward pass alike.
// One set of functions, so a primed state is bit-identical wherever it is made.

#include "spikeservo/snn/detail/forward_kernels.hpp"
#include "spikeservo/snn/snn_policy.hpp"

namespace spikeservo::snn::detail {

// The projection of o into the LIF layer's input current, w.x (fc1, LayerNorm, SiLU, fc2). It
// depends on o alone, so the priming steps and the step after them share one.
template <class S>
void project(const StepConstants<S>& c, const ObsVec<S>& o, StepScratch<S>& w) {
  const SnnParams<S>& p = c.params;
  affine(p.fc1_weight, p.fc1_bias.data(), o.data(), w.a1.data());
  layer_norm_silu(w.a1.size(), w.a1.data(), p.ln_weight.data(), p.ln_bias.data(), c.layer_norm_eps, w.nrm.data(),
                  w.y.data(), w.h.data());
  affine(p.fc2_weight, p.fc2_bias.data(), w.h.data(), w.x.data());
}

// Advances `state` (v, i, the output stages) by one control step from the projected input w.x and
// writes the leaky output, before any command limit, to cmd. Returns the step's hidden spike count.
template <class S, class Spike>
S advance(const StepConstants<S>& c, const Spike& spike, SnnState<S>& state, StepScratch<S>& w, S* cmd) {
  const SnnParams<S>& p = c.params;
  const S spikes = lif_forward(c.lif, spike, w.x.size(), w.x.data(), state.v.data(), state.i.data(), w.rbar.data(),
                               static_cast<S*>(nullptr));
  S tanh_u[kCmdDim], raw[kCmdDim];
  readout(p.readout_weight, p.readout_bias.data(), c.v_max_mps, w.rbar.data(), tanh_u, raw);
  leaky_output(c.output_decay, c.output_stages, raw, state.output, cmd);
  return spikes;
}

// model.prime_steps control steps on the episode's first observation, already projected into w.x,
// their commands discarded: the LIF state and the output stages start where that observation
// leads them, not from rest.
template <class S, class Spike>
void prime(const StepConstants<S>& c, const Spike& spike, int prime_steps, SnnState<S>& state, StepScratch<S>& w) {
  S discarded[kCmdDim];
  for (int k = 0; k < prime_steps; ++k) (void)advance(c, spike, state, w, discarded);
}

}  // namespace spikeservo::snn::detail
