#pragma once
// The learnable parameters of the policy, under PyTorch state_dict names. Shapes are torch's
// [out, in]; in memory the matrices are Eigen's column-major, so column j holds the weights leaving
// input j (the forward pass accumulates column by column). Checkpoints convert to row-major.

#include "spikeservo/snn/snn_config.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <string_view>

namespace spikeservo::snn {

inline constexpr std::array<std::string_view, 8> kTensorNames{
    "fc1.weight", "fc1.bias", "ln.weight", "ln.bias", "fc2.weight", "fc2.bias", "readout.weight", "readout.bias"};

template <class S>
struct SnnParams {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;

  Mat fc1_weight;      // [proj_hidden, 6]
  Vec fc1_bias;        // [proj_hidden]
  Vec ln_weight;       // [proj_hidden], LayerNorm gain
  Vec ln_bias;         // [proj_hidden]
  Mat fc2_weight;      // [neurons, proj_hidden]
  Vec fc2_bias;        // [neurons]
  Mat readout_weight;  // [3, neurons]
  Vec readout_bias;    // [3]

  // All zero, sized for `m` (gradient accumulators, Adam moments).
  static SnnParams zeros(const SnnModelConfig& m);
  // PyTorch's default initialisation, drawn from spikeservo::Rng(seed): Linear weight and bias
  // U(-1/sqrt(fan_in), 1/sqrt(fan_in)) (kaiming_uniform_ with a = sqrt(5)), LayerNorm gain 1 and
  // bias 0. Draw order: fc1.weight row-major, fc1.bias, fc2.weight, fc2.bias, readout.weight,
  // readout.bias. The same seed gives the same values for float and double (drawn in double).
  static SnnParams pytorch_default(const SnnModelConfig& m, std::uint64_t seed);

  // Calls f(name, tensor_a, tensor_b, ...) for the eight tensors of each argument, in kTensorNames
  // order. `tensor` is an Eigen matrix or vector; its torch shape is [rows, cols] or [rows].
  template <class F, class... P>
  static void for_each(F&& f, P&... p) {
    f(kTensorNames[0], p.fc1_weight...);
    f(kTensorNames[1], p.fc1_bias...);
    f(kTensorNames[2], p.ln_weight...);
    f(kTensorNames[3], p.ln_bias...);
    f(kTensorNames[4], p.fc2_weight...);
    f(kTensorNames[5], p.fc2_bias...);
    f(kTensorNames[6], p.readout_weight...);
    f(kTensorNames[7], p.readout_bias...);
  }

  [[nodiscard]] bool matches(const SnnModelConfig& m) const;  // every shape as `m` says
  [[nodiscard]] bool same_shapes(const SnnParams& o) const;
  [[nodiscard]] bool all_finite() const;
  [[nodiscard]] std::size_t size() const;  // number of scalars

  template <class T>
  [[nodiscard]] SnnParams<T> cast() const {
    SnnParams<T> out;
    out.fc1_weight = fc1_weight.template cast<T>();
    out.fc1_bias = fc1_bias.template cast<T>();
    out.ln_weight = ln_weight.template cast<T>();
    out.ln_bias = ln_bias.template cast<T>();
    out.fc2_weight = fc2_weight.template cast<T>();
    out.fc2_bias = fc2_bias.template cast<T>();
    out.readout_weight = readout_weight.template cast<T>();
    out.readout_bias = readout_bias.template cast<T>();
    return out;
  }

  bool operator==(const SnnParams& o) const;
};

// The torch shape of each tensor for a model config, in kTensorNames order ({rows, cols}; cols = 0
// for a vector).
std::array<std::array<int, 2>, 8> tensor_shapes(const SnnModelConfig& m);

extern template struct SnnParams<float>;
extern template struct SnnParams<double>;

}  // namespace spikeservo::snn
