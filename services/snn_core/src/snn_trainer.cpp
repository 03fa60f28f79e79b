#include "spikeservo/snn/snn_trainer.hpp"

#include <stdexcept>

namespace spikeservo::snn {

template <class S>
SnnTrainer<S>::SnnTrainer(const SnnConfig& config, SnnParams<S> initial)
    : config_(config),
      params_(std::move(initial)),
      grad_(SnnParams<S>::zeros(config.model)),
      adam_(config.training.optimiser, config.model),
      bptt_(config.model, config.training) {
  if (!params_.matches(config_.model)) throw std::invalid_argument("SnnTrainer: parameters do not fit the model config");
  if (!params_.all_finite()) throw std::invalid_argument("SnnTrainer: parameters hold a non-finite value");
}

template <class S>
SnnLoss<S> SnnTrainer<S>::train_episode(const Eigen::Ref<const ObsSeq>& obs, const Eigen::Ref<const CmdSeq>& targets) {
  if (obs.cols() != targets.cols()) {
    throw std::invalid_argument("SnnTrainer: " + std::to_string(obs.cols()) + " observations but " +
                                std::to_string(targets.cols()) + " targets");
  }
  bptt_.forward(params_, obs);
  return end_episode(targets);
}

template <class S>
void SnnTrainer<S>::begin_episode() {
  bptt_.begin_episode(params_);
}

template <class S>
SnnStep<S> SnnTrainer<S>::step(const ObsVec<S>& o) {
  return bptt_.step(o);
}

template <class S>
SnnLoss<S> SnnTrainer<S>::end_episode(const Eigen::Ref<const CmdSeq>& targets) {
  const SnnLoss<S> loss = bptt_.backward(targets, grad_);
  adam_.step(params_, grad_);
  ++episodes_;
  return loss;
}

template <class S>
void SnnTrainer<S>::restore(SnnParams<S> params, AdamState<S> optimiser, std::uint64_t episodes) {
  if (!params.matches(config_.model)) throw std::invalid_argument("restore: parameters do not fit the model config");
  if (!params.all_finite()) throw std::invalid_argument("restore: parameters hold a non-finite value");
  Adam<S> adam(config_.training.optimiser, config_.model);
  adam.set_state(std::move(optimiser));  // validates before anything of ours changes
  params_ = std::move(params);
  adam_ = std::move(adam);
  episodes_ = episodes;
}

template class SnnTrainer<float>;
template class SnnTrainer<double>;

}  // namespace spikeservo::snn
