#pragma once
// Shared fixtures for the snn_core tests: small model configs and seeded episodes.

#include "spikeservo/common/rng.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_config.hpp"

#include <cmath>

namespace spikeservo::snn::testing {

// Layer sizes that are not multiples of the kernel block (16), so partial blocks are exercised.
inline SnnModelConfig small_model(int hidden = 5, int neurons = 7) {
  SnnModelConfig m;
  m.proj_hidden = hidden;
  m.neurons = neurons;
  m.output_decay = 0.0;  // the paper's memoryless readout; tests of the leaky output set their own
  return m;
}

template <class S>
Eigen::Matrix<S, kObsDim, Eigen::Dynamic> random_obs(Rng& rng, Eigen::Index steps, double lo = -1.0, double hi = 1.0) {
  Eigen::Matrix<S, kObsDim, Eigen::Dynamic> o(kObsDim, steps);
  for (Eigen::Index t = 0; t < steps; ++t) {
    for (int j = 0; j < kObsDim; ++j) o(j, t) = static_cast<S>(rng.uniform(lo, hi));
  }
  return o;
}

template <class S>
Eigen::Matrix<S, kCmdDim, Eigen::Dynamic> random_targets(Rng& rng, Eigen::Index steps) {
  Eigen::Matrix<S, kCmdDim, Eigen::Dynamic> y(kCmdDim, steps);
  for (Eigen::Index t = 0; t < steps; ++t) {
    for (int j = 0; j < kCmdDim; ++j) y(j, t) = static_cast<S>(rng.uniform(-0.3, 0.3));
  }
  return y;
}

// A visual-servo-like episode: the target's image offset and scale relax smoothly from a random
// start (time constant ~80 control steps), with small motion cues; o = [q, dx, dy, s, gx, gy].
template <class S>
Eigen::Matrix<S, kObsDim, Eigen::Dynamic> servo_obs(Rng& rng, Eigen::Index steps) {
  Eigen::Matrix<S, kObsDim, Eigen::Dynamic> o(kObsDim, steps);
  const double dx0 = rng.uniform(-0.8, 0.8), dy0 = rng.uniform(-0.5, 0.5), s0 = rng.uniform(0.05, 0.3);
  const double tau = rng.uniform(60.0, 120.0), phase = rng.uniform(0.0, 6.28);
  for (Eigen::Index t = 0; t < steps; ++t) {
    const double e = std::exp(-static_cast<double>(t) / tau);
    const double wobble = 0.05 * std::sin(0.03 * static_cast<double>(t) + phase);
    const double dx = dx0 * e + wobble, dy = dy0 * e - 0.5 * wobble, s = 0.6 - (0.6 - s0) * e;
    o.col(t) << S(1), static_cast<S>(dx), static_cast<S>(dy), static_cast<S>(s), static_cast<S>(-dx0 * e / tau * 20.0),
        static_cast<S>(-dy0 * e / tau * 20.0);
  }
  return o;
}

// The expert of the synthetic imitation task: a smooth, known function of the observation.
template <class S>
Eigen::Matrix<S, kCmdDim, Eigen::Dynamic> servo_expert(const Eigen::Matrix<S, kObsDim, Eigen::Dynamic>& o) {
  Eigen::Matrix<S, kCmdDim, Eigen::Dynamic> y(kCmdDim, o.cols());
  for (Eigen::Index t = 0; t < o.cols(); ++t) {
    const double dx = static_cast<double>(o(1, t)), dy = static_cast<double>(o(2, t)), s = static_cast<double>(o(3, t));
    y.col(t) << static_cast<S>(0.35 * std::tanh(3.0 * (0.6 - s))), static_cast<S>(-0.35 * std::tanh(1.5 * dx)),
        static_cast<S>(-0.25 * std::tanh(2.0 * dy));
  }
  return y;
}

}  // namespace spikeservo::snn::testing
