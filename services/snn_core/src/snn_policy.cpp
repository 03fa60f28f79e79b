#include "spikeservo/snn/snn_policy.hpp"

#include "spikeservo/snn/detail/untaped_step.hpp"

#include <stdexcept>

namespace spikeservo::snn {

template <class S>
SnnModel<S>::SnnModel(const SnnModelConfig& config, SnnParams<S> params)
    : config_(config),
      params_(std::move(params)),
      lif_(LifConstants<S>::from(config)),
      v_max_(config.v_max_mps.cast<S>()),
      eps_(static_cast<S>(config.layer_norm_eps)),
      output_decay_(static_cast<S>(config.output_decay)),
      command_limit_(config.command_limit_mps.cast<S>()) {
  config_.validate(config::Checker("model"));
  if (!params_.matches(config_)) throw std::invalid_argument("SNN parameters do not have the shapes the model config gives");
  if (!params_.all_finite()) throw std::invalid_argument("SNN parameters hold a non-finite value");
}

template <class S>
SnnPolicy<S>::SnnPolicy(std::shared_ptr<const SnnModel<S>> model) : model_(std::move(model)) {
  if (!model_) throw std::invalid_argument("SnnPolicy needs a model");
  size_buffers();
  reset();
}

template <class S>
void SnnPolicy<S>::size_buffers() {
  const auto& m = model_->config();
  state_.v.resize(m.neurons);
  state_.i.resize(m.neurons);
  scratch_.resize(m);
}

template <class S>
void SnnPolicy<S>::reset() {
  state_.v.setConstant(model_->lif().v_leak);
  state_.i.setZero();
  state_.output.setZero();
  scratch_.rbar.setZero();
  primed_ = false;
}

template <class S>
void SnnPolicy<S>::set_model(std::shared_ptr<const SnnModel<S>> model) {
  if (!model) throw std::invalid_argument("SnnPolicy::set_model needs a model");
  const bool same_state_shape = model->config().neurons == model_->config().neurons &&
                          model->config().proj_hidden == model_->config().proj_hidden &&
                          model->config().output_stages == model_->config().output_stages;
  model_ = std::move(model);
  if (!same_state_shape) {
    size_buffers();
    reset();
  }
}

template <class S>
SnnStep<S> SnnPolicy<S>::step(const ObsVec<S>& o) {
  const SnnModel<S>& m = *model_;
  const detail::StepConstants<S> c = m.step_constants();
  const detail::HeavisideSpike<S> spike;
  detail::project(c, o, scratch_);
  if (!primed_) {
    detail::prime(c, spike, m.config().prime_steps, state_, scratch_);
    primed_ = true;
  }
  SnnStep<S> out;
  const S spikes = detail::advance(c, spike, state_, scratch_, out.v_cmd_mps.data());
  detail::limit_command(m.command_limit_mps(), out.v_cmd_mps.data());
  out.spikes = static_cast<std::uint32_t>(spikes);
  out.rate = spikes / static_cast<S>(static_cast<double>(m.config().neurons) * m.lif().steps);
  return out;
}

template class SnnModel<float>;
template class SnnModel<double>;
template class SnnPolicy<float>;
template class SnnPolicy<double>;

}  // namespace spikeservo::snn
