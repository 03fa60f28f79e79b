#include "spikeservo/snn/adam.hpp"

#include <cmath>
#include <stdexcept>

namespace spikeservo::snn {

template <class S>
void adam_update(std::span<S> param, std::span<const S> grad, std::span<S> exp_avg, std::span<S> exp_avg_sq,
                 std::uint64_t step, const AdamConfig& c) {
  const double bias_correction1 = 1.0 - std::pow(c.beta1, static_cast<double>(step));
  const double bias_correction2 = 1.0 - std::pow(c.beta2, static_cast<double>(step));
  const auto step_size = static_cast<S>(c.lr / bias_correction1);
  const auto bc2_sqrt = static_cast<S>(std::sqrt(bias_correction2));
  const auto wd = static_cast<S>(c.weight_decay);
  const auto w1 = static_cast<S>(1.0 - c.beta1);
  const auto b2 = static_cast<S>(c.beta2);
  const auto w2 = static_cast<S>(1.0 - c.beta2);
  const auto eps = static_cast<S>(c.eps);
  const bool decay = c.weight_decay != 0.0;
  for (std::size_t k = 0; k < param.size(); ++k) {
    const S g = decay ? grad[k] + wd * param[k] : grad[k];  // grad.add(param, alpha=weight_decay)
    S& m = exp_avg[k];
    // exp_avg.lerp_(grad, 1 - beta1): torch's lerp switches formula at weight 0.5.
    m = std::abs(w1) < S(0.5) ? m + w1 * (g - m) : g - (g - m) * (S(1) - w1);
    S& v = exp_avg_sq[k];
    v = v * b2 + w2 * g * g;                    // mul_(beta2).addcmul_(grad, grad, value=1 - beta2)
    const S denom = std::sqrt(v) / bc2_sqrt + eps;  // (exp_avg_sq.sqrt() / bc2_sqrt).add_(eps)
    param[k] = param[k] + -step_size * m / denom;   // addcdiv_(exp_avg, denom, value=-step_size)
  }
}

template <class S>
Adam<S>::Adam(const AdamConfig& config, const SnnModelConfig& model) : config_(config) {
  config_.validate(config::Checker("optimiser"));
  state_.exp_avg = SnnParams<S>::zeros(model);
  state_.exp_avg_sq = SnnParams<S>::zeros(model);
}

template <class S>
void Adam<S>::step(SnnParams<S>& params, const SnnParams<S>& grad) {
  if (!params.same_shapes(grad) || !params.same_shapes(state_.exp_avg)) {
    throw std::invalid_argument("Adam::step: parameter, gradient and moment shapes differ");
  }
  AdamConfig at_step = config_;
  at_step.lr = next_learning_rate();
  ++state_.step;
  SnnParams<S>::for_each(
      [&](std::string_view, auto& p, const auto& g, auto& m, auto& v) {
        const auto n = static_cast<std::size_t>(p.size());
        adam_update<S>({p.data(), n}, {g.data(), n}, {m.data(), n}, {v.data(), n}, state_.step, at_step);
      },
      params, grad, state_.exp_avg, state_.exp_avg_sq);
}

template <class S>
void Adam<S>::set_state(AdamState<S> state) {
  if (!state.exp_avg.same_shapes(state_.exp_avg) || !state.exp_avg_sq.same_shapes(state_.exp_avg_sq)) {
    throw std::invalid_argument("Adam state shapes do not match the model");
  }
  if (!state.exp_avg.all_finite() || !state.exp_avg_sq.all_finite()) {
    throw std::invalid_argument("Adam state holds a non-finite value");
  }
  bool non_negative = true;
  SnnParams<S>::for_each([&](std::string_view, const auto& v) { non_negative = non_negative && (v.array() >= S(0)).all(); },
                         state.exp_avg_sq);
  if (!non_negative) throw std::invalid_argument("Adam state: exp_avg_sq holds a negative value");
  state_ = std::move(state);
}

template void adam_update<float>(std::span<float>, std::span<const float>, std::span<float>, std::span<float>,
                                 std::uint64_t, const AdamConfig&);
template void adam_update<double>(std::span<double>, std::span<const double>, std::span<double>, std::span<double>,
                                  std::uint64_t, const AdamConfig&);
template class Adam<float>;
template class Adam<double>;

}  // namespace spikeservo::snn
