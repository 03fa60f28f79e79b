#include "spikeservo/snn/snn_bptt.hpp"

#include "spikeservo/snn/detail/untaped_step.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace spikeservo::snn {

std::size_t warmup_steps(const SnnLossConfig& loss, std::size_t episode_steps) {
  // The paper's floor(0.3 T_ep), evaluated in double as Python would.
  const auto frac = static_cast<std::size_t>(std::floor(loss.warmup_fraction * static_cast<double>(episode_steps)));
  return std::min(static_cast<std::size_t>(loss.warmup_max_steps), frac);
}

template <class S>
SnnBptt<S>::SnnBptt(const SnnModelConfig& model, const SnnTrainingConfig& training)
    : model_(model),
      training_(training),
      lif_(LifConstants<S>::from(model)),
      v_max_(model.v_max_mps.cast<S>()),
      eps_(static_cast<S>(model.layer_norm_eps)),
      output_decay_(static_cast<S>(model.output_decay)) {
  model_.validate(config::Checker("model"));
  training_.validate(config::Checker("training"));
  state_.v.setZero(model_.neurons);
  state_.i.setZero(model_.neurons);
  a1_.setZero(model_.proj_hidden);
  x_.setZero(model_.neurons);
  gv_.setZero(model_.neurons);
  gi_.setZero(model_.neurons);
  prime_scratch_.resize(model_);
  primed_state_ = state_;
}

template <class S>
void SnnBptt<S>::reserve(Eigen::Index max_steps) {
  ensure_capacity(max_steps);
}

template <class S>
void SnnBptt<S>::ensure_capacity(Eigen::Index steps) {
  if (steps <= capacity_) return;
  const Eigen::Index cap = std::max<Eigen::Index>({steps, 2 * capacity_, 64});
  const Eigen::Index hid = model_.proj_hidden, n = model_.neurons;
  obs_.conservativeResize(Eigen::NoChange, cap);
  nrm_.conservativeResize(hid, cap);
  y_.conservativeResize(hid, cap);
  h_.conservativeResize(hid, cap);
  inv_std_.conservativeResize(cap);
  vd_.conservativeResize(n, cap * lif_.steps);
  rbar_.conservativeResize(n, cap);
  tanh_.conservativeResize(Eigen::NoChange, cap);
  cmd_.conservativeResize(Eigen::NoChange, cap);
  spikes_.resize(static_cast<std::size_t>(cap));
  if (training_.truncation_steps > 0) {
    const auto boundaries = static_cast<std::size_t>(cap / training_.truncation_steps);
    boundary_states_.reserve(boundaries);
    while (boundary_states_.size() < boundaries) {
      boundary_states_.push_back({Vec::Zero(model_.neurons), Vec::Zero(model_.neurons)});
    }
  }
  dcmd_.resize(Eigen::NoChange, cap);
  du_.resize(Eigen::NoChange, cap);
  drbar_.resize(n, cap);
  gx_.resize(n, cap);
  gh_.resize(hid, cap);
  sig_.resize(hid, cap);
  rate_grad_.resize(cap);
  capacity_ = cap;
}

template <class S>
void SnnBptt<S>::set_spike_forward(SpikeForward forward, S smooth_offset) {
  spike_forward_ = forward;
  smooth_offset_ = smooth_offset;
}

template <class S>
void SnnBptt<S>::begin_episode(const SnnParams<S>& params) {
  if (!params.matches(model_)) throw std::invalid_argument("SnnBptt: parameters do not fit the model config");
  params_ = &params;
  steps_ = 0;
  boundary_count_ = 0;
  state_.v.setConstant(lif_.v_leak);
  state_.i.setZero();
  state_.output.setZero();
}

template <class S>
SnnStep<S> SnnBptt<S>::step(const ObsVec<S>& o) {
  if (params_ == nullptr) throw std::logic_error("SnnBptt::step before begin_episode");
  ensure_capacity(steps_ + 1);
  const SnnParams<S>& p = *params_;
  const Eigen::Index t = steps_;
  const Eigen::Index n = model_.neurons;
  const int trunc = training_.truncation_steps;
  if (t == 0 && model_.prime_steps > 0) {
    // Untaped: the primed state enters step 0 as a constant, as at a truncation boundary.
    const detail::StepConstants<S> c{p, lif_, v_max_, eps_, output_decay_, model_.output_stages};
    detail::project(c, o, prime_scratch_);
    with_spike([&](const auto& spike) {
      detail::prime(c, spike, model_.prime_steps, state_, prime_scratch_);
      return 0;
    });
    if (pinned_primed_) state_ = *pinned_primed_;
  }
  if (t == 0) primed_state_ = state_;  // pre-sized: no allocation
  if (trunc > 0 && t > 0 && t % trunc == 0) {
    const auto k = static_cast<std::size_t>(t / trunc - 1);
    if (k < pinned_.size()) state_ = pinned_[k];
    if (k >= boundary_states_.size()) boundary_states_.resize(k + 1);  // only beyond reserve()
    boundary_states_[k].v = state_.v;  // pre-sized: no allocation
    boundary_states_[k].i = state_.i;
    boundary_states_[k].output = state_.output;
    boundary_count_ = k + 1;
  }
  obs_.col(t) = o;
  detail::affine(p.fc1_weight, p.fc1_bias.data(), o.data(), a1_.data());
  inv_std_[t] = detail::layer_norm_silu(a1_.size(), a1_.data(), p.ln_weight.data(), p.ln_bias.data(), eps_,
                                        nrm_.col(t).data(), y_.col(t).data(), h_.col(t).data());
  detail::affine(p.fc2_weight, p.fc2_bias.data(), h_.col(t).data(), x_.data());
  const S spikes = with_spike([&](const auto& spike) {
    return detail::lif_forward(lif_, spike, n, x_.data(), state_.v.data(), state_.i.data(), rbar_.col(t).data(),
                               vd_.data() + t * n * lif_.steps);
  });
  SnnStep<S> out;
  S raw[kCmdDim];
  detail::readout(p.readout_weight, p.readout_bias.data(), v_max_, rbar_.col(t).data(), tanh_.col(t).data(), raw);
  detail::leaky_output(output_decay_, model_.output_stages, raw, state_.output, cmd_.col(t).data());
  out.v_cmd_mps = cmd_.col(t);
  out.spikes = static_cast<std::uint32_t>(std::max(S(0), spikes));
  out.rate = spikes / static_cast<S>(static_cast<double>(n) * lif_.steps);
  spikes_[static_cast<std::size_t>(t)] = out.spikes;
  ++steps_;
  return out;
}

template <class S>
void SnnBptt<S>::forward(const SnnParams<S>& params, const Eigen::Ref<const ObsSeq>& obs) {
  ensure_capacity(obs.cols());
  begin_episode(params);
  for (Eigen::Index t = 0; t < obs.cols(); ++t) step(obs.col(t));
}

template <class S>
S SnnBptt<S>::min_threshold_margin() const {
  if (steps_ == 0) return std::numeric_limits<S>::infinity();
  return (vd_.leftCols(steps_ * lif_.steps).array() - lif_.v_th).abs().minCoeff();
}

template <class S>
SnnLoss<S> SnnBptt<S>::loss(const Eigen::Ref<const CmdSeq>& targets) {
  return compute_loss(targets, false);
}

template <class S>
SnnLoss<S> SnnBptt<S>::compute_loss(const Eigen::Ref<const CmdSeq>& targets, bool with_grad) {
  if (steps_ == 0) throw std::invalid_argument("SnnBptt: no recorded episode");
  if (targets.cols() != steps_) {
    throw std::invalid_argument("SnnBptt: " + std::to_string(targets.cols()) + " targets for an episode of " +
                                std::to_string(steps_) + " steps");
  }
  const SnnLossConfig& lc = training_.loss;
  const Eigen::Index T = steps_;
  const auto nw = static_cast<Eigen::Index>(warmup_steps(lc, static_cast<std::size_t>(T)));
  const Eigen::Index nt = T - nw;  // |𝒯| >= 1: N_w <= floor(0.99 T) < T
  const auto n = static_cast<Eigen::Index>(model_.neurons);
  SnnLoss<S> L;
  L.steps = static_cast<std::size_t>(T);
  L.warmup_steps = static_cast<std::size_t>(nw);
  const auto cmd = cmd_.leftCols(T);
  if (with_grad) dcmd_.leftCols(T).setZero();

  // L_bc = 1/(3|𝒯|) sum_{t in 𝒯} sum_j w_j (v_cmd - v_E)^2   (paper eq. 10)
  const CmdVec<S> w = lc.bc_axis_weights.cast<S>();
  const S bc_norm = S(1) / (S(3) * static_cast<S>(nt));
  const S bc_g = static_cast<S>(lc.bc_weight) * S(2) * bc_norm;
  S bc = 0;
  for (Eigen::Index t = nw; t < T; ++t) {
    const CmdVec<S> d = cmd.col(t) - targets.col(t);
    bc += (w.array() * d.array().square()).sum();
    if (with_grad) dcmd_.col(t).array() += bc_g * w.array() * d.array();
  }
  L.bc = bc * bc_norm;

  // L_jerk = 1/(T_ep - 2) sum_{t=2}^{T_ep-1} |v_t - 2 v_{t-1} + v_{t-2}|^2   (paper eq. 11);
  // undefined below three steps, where it is taken as 0.
  if (T >= 3) {
    const S jn = S(1) / static_cast<S>(T - 2);
    const S jg = static_cast<S>(lc.jerk_weight) * S(2) * jn;
    S jerk = 0;
    for (Eigen::Index t = 2; t < T; ++t) {
      const CmdVec<S> j = cmd.col(t) - S(2) * cmd.col(t - 1) + cmd.col(t - 2);
      jerk += j.squaredNorm();
      if (with_grad) {
        dcmd_.col(t) += jg * j;
        dcmd_.col(t - 1) -= S(2) * jg * j;
        dcmd_.col(t - 2) += jg * j;
      }
    }
    L.jerk = jerk * jn;
  }

  // L_rate = max(0, r_low - rbar)^2 + max(0, rbar - r_high)^2 (eq. 12): with rbar over 𝒯 and
  // neurons ("episode"), or per step over neurons and then averaged over 𝒯 ("step").
  const S lo = static_cast<S>(lc.rate_low), hi = static_cast<S>(lc.rate_high);
  const S rw = static_cast<S>(lc.rate_weight);
  const S count = static_cast<S>(nt) * static_cast<S>(n);
  L.rbar = rbar_.middleCols(nw, nt).sum() / count;
  if (lc.rate_penalty == "step") {
    S rate = 0;
    for (Eigen::Index t = nw; t < T; ++t) {
      const S r = rbar_.col(t).sum() / static_cast<S>(n);
      const S below = std::max(S(0), lo - r), above = std::max(S(0), r - hi);
      rate += below * below + above * above;
      rate_grad_[t] = rw * (S(2) * above - S(2) * below) / count;
    }
    L.rate = rate / static_cast<S>(nt);
  } else {
    const S below = std::max(S(0), lo - L.rbar), above = std::max(S(0), L.rbar - hi);
    L.rate = below * below + above * above;
    rate_grad_.segment(nw, nt).setConstant(rw * (S(2) * above - S(2) * below) / count);
  }

  L.total = static_cast<S>(lc.bc_weight) * L.bc + static_cast<S>(lc.jerk_weight) * L.jerk +
            static_cast<S>(lc.rate_weight) * L.rate;
  return L;
}

template <class S>
SnnLoss<S> SnnBptt<S>::backward(const Eigen::Ref<const CmdSeq>& targets, SnnParams<S>& grad) {
  if (params_ == nullptr) throw std::logic_error("SnnBptt::backward before a forward pass");
  const SnnLoss<S> L = compute_loss(targets, true);
  const SnnParams<S>& p = *params_;
  if (!grad.matches(model_)) grad = SnnParams<S>::zeros(model_);
  const Eigen::Index T = steps_;
  const auto nw = static_cast<Eigen::Index>(L.warmup_steps);
  const Eigen::Index n = model_.neurons;
  const int K = lif_.steps;

  const int trunc = training_.truncation_steps;
  // Leaky output, stage by stage from the last: y_t = d y_{t-1} + (1 - d) x_t, so dL/dy_t collects
  // d dL/dy_{t+1} (except across a truncation boundary, where the state entering the step is a
  // constant), and dL/dx_t = (1 - d) dL/dy_t is the next stage's dL/dy.
  auto du = du_.leftCols(T);
  du = dcmd_.leftCols(T);
  if (output_decay_ != S(0)) {
    for (int stage = 0; stage < model_.output_stages; ++stage) {
      CmdVec<S> carry = CmdVec<S>::Zero();
      for (Eigen::Index t = T - 1; t >= 0; --t) {
        carry = du.col(t) + output_decay_ * carry;
        du.col(t) = (S(1) - output_decay_) * carry;
        if (trunc > 0 && t > 0 && t % trunc == 0) carry.setZero();
      }
    }
  }
  // Readout: vmax * tanh(u), u = W_o rbar + b_o.
  du.array() *= (S(1) - tanh_.leftCols(T).array().square()).colwise() * v_max_.array();
  const auto rbar = rbar_.leftCols(T);
  grad.readout_weight.noalias() = du * rbar.transpose();
  grad.readout_bias = du.rowwise().sum();
  auto drbar = drbar_.leftCols(T);
  drbar.noalias() = p.readout_weight.transpose() * du;
  drbar.rightCols(T - nw).array().rowwise() += rate_grad_.segment(nw, T - nw).transpose().array();
  // rbar = (1/T) sum_k z_k, so every z_k of a control step gets dL/drbar / T.
  drbar /= static_cast<S>(K);

  // LIF, backwards through control steps and their internal steps.
  gv_.setZero();
  gi_.setZero();
  with_spike([&](const auto& spike) {
    for (Eigen::Index t = T - 1; t >= 0; --t) {
      detail::lif_backward(lif_, spike, n, vd_.data() + t * n * K, drbar.col(t).data(), gv_.data(), gi_.data(),
                           gx_.col(t).data());
      // The state entering step t was detached: it is a constant of the graph from here on.
      if (trunc > 0 && t > 0 && t % trunc == 0) {
        gv_.setZero();
        gi_.setZero();
      }
    }
    return 0;
  });

  // fc2: x = W2 h + b2.
  const auto gx = gx_.leftCols(T);
  grad.fc2_weight.noalias() = gx * h_.leftCols(T).transpose();
  grad.fc2_bias = gx.rowwise().sum();
  auto gh = gh_.leftCols(T);
  gh.noalias() = p.fc2_weight.transpose() * gx;

  // SiLU: d/dy [y sigma(y)] = sigma (1 + y (1 - sigma)), as torch's silu_backward.
  const auto y = y_.leftCols(T).array();
  auto sig = sig_.leftCols(T).array();
  sig = S(1) / (S(1) + (-y).exp());
  gh.array() *= sig * (S(1) + y * (S(1) - sig));

  // LayerNorm: y = gain * nrm + bias, nrm = (a - mean) * inv_std.
  const auto nrm = nrm_.leftCols(T);
  grad.ln_weight = (gh.array() * nrm.array()).rowwise().sum().matrix();
  grad.ln_bias = gh.rowwise().sum();
  gh.array().colwise() *= p.ln_weight.array();  // now dL/dnrm
  const S inv_h = S(1) / static_cast<S>(model_.proj_hidden);
  for (Eigen::Index t = 0; t < T; ++t) {
    auto g = gh.col(t);
    const S mean_g = g.sum() * inv_h;
    const S mean_gn = g.dot(nrm.col(t)) * inv_h;
    g = (inv_std_[t] * (g.array() - mean_g - nrm.col(t).array() * mean_gn)).matrix();  // now dL/da1
  }

  // fc1: a1 = W1 o + b1.
  grad.fc1_weight.noalias() = gh * obs_.leftCols(T).transpose();
  grad.fc1_bias = gh.rowwise().sum();
  return L;
}

template class SnnBptt<float>;
template class SnnBptt<double>;

}  // namespace spikeservo::snn
