#pragma once
// Adam exactly as torch.optim.Adam's single-tensor path (amsgrad off, maximize off): L2 weight
// decay added to the gradient, bias-corrected moments, eps added after the bias-corrected square
// root, and torch's order of floating-point operations (lerp for the first moment, addcmul for
// the second, addcdiv for the update). Bias corrections are computed in double, as torch does in
// Python, then rounded to the tensor's type.

#include "spikeservo/snn/snn_config.hpp"
#include "spikeservo/snn/snn_params.hpp"

#include <cstdint>
#include <span>

namespace spikeservo::snn {

// One Adam update of one tensor at 1-based step `step`.
template <class S>
void adam_update(std::span<S> param, std::span<const S> grad, std::span<S> exp_avg, std::span<S> exp_avg_sq,
                 std::uint64_t step, const AdamConfig& c);

template <class S>
struct AdamState {
  SnnParams<S> exp_avg;     // torch's state['exp_avg'] per parameter
  SnnParams<S> exp_avg_sq;  // state['exp_avg_sq']
  std::uint64_t step = 0;   // state['step'], the number of updates done
};

template <class S>
class Adam {
 public:
  Adam(const AdamConfig& config, const SnnModelConfig& model);

  // One update of every tensor of `params` with gradient `grad`, at next_learning_rate() (the
  // schedule resumes with a restored state).
  void step(SnnParams<S>& params, const SnnParams<S>& grad);
  // The rate the next step() uses: config.learning_rate of the updates done.
  [[nodiscard]] double next_learning_rate() const { return config_.learning_rate(state_.step); }

  [[nodiscard]] const AdamState<S>& state() const { return state_; }
  // Throws std::invalid_argument (and keeps the current state) if shapes differ or values are
  // not finite / the second moment is negative.
  void set_state(AdamState<S> state);
  [[nodiscard]] const AdamConfig& config() const { return config_; }

 private:
  AdamConfig config_;
  AdamState<S> state_;
};

extern template class Adam<float>;
extern template class Adam<double>;

}  // namespace spikeservo::snn
