#pragma once
// What the learner service calls: one Adam update per episode from the episode's observations and
// the expert's commands (paper Algorithm 1). Owns the parameters, the optimiser state and the
// episode counter, so a checkpoint of those resumes training exactly.

#include "spikeservo/snn/adam.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_config.hpp"
#include "spikeservo/snn/snn_params.hpp"

#include <cstdint>

namespace spikeservo::snn {

template <class S>
class SnnTrainer {
 public:
  using ObsSeq = typename SnnBptt<S>::ObsSeq;
  using CmdSeq = typename SnnBptt<S>::CmdSeq;

  SnnTrainer(const SnnConfig& config, SnnParams<S> initial);

  // Forward over the episode, loss, BPTT, one Adam step; the returned loss is the one before the
  // update.
  SnnLoss<S> train_episode(const Eigen::Ref<const ObsSeq>& obs, const Eigen::Ref<const CmdSeq>& targets);

  // The same in streaming form, for a learner that predicts online: begin_episode(), step() per
  // control step (returns the command, as the inference policy would), end_episode(targets).
  void begin_episode();
  SnnStep<S> step(const ObsVec<S>& o);
  SnnLoss<S> end_episode(const Eigen::Ref<const CmdSeq>& targets);

  [[nodiscard]] const SnnConfig& config() const { return config_; }
  [[nodiscard]] const SnnParams<S>& params() const { return params_; }
  [[nodiscard]] const SnnParams<S>& last_gradient() const { return grad_; }
  [[nodiscard]] const AdamState<S>& optimiser_state() const { return adam_.state(); }
  // Adam's rate for the next train_episode (optimiser.lr_decay_*).
  [[nodiscard]] double next_learning_rate() const { return adam_.next_learning_rate(); }
  [[nodiscard]] std::uint64_t episodes() const { return episodes_; }
  [[nodiscard]] SnnBptt<S>& engine() { return bptt_; }

  // Replaces parameters, optimiser state and episode counter together (a resumed checkpoint).
  // Throws std::invalid_argument and changes nothing if any of them does not fit the model.
  void restore(SnnParams<S> params, AdamState<S> optimiser, std::uint64_t episodes);

 private:
  SnnConfig config_;
  SnnParams<S> params_;
  SnnParams<S> grad_;
  Adam<S> adam_;
  SnnBptt<S> bptt_;
  std::uint64_t episodes_ = 0;
};

extern template class SnnTrainer<float>;
extern template class SnnTrainer<double>;

}  // namespace spikeservo::snn
