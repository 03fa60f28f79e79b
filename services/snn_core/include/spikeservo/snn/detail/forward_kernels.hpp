#pragma once
// The non-spiking parts of one control step (projection and readout), shared by the streaming
// policy and the training forward pass. Each output is accumulated in a fixed order (increasing
// input index) with fixed-size blocks, so both callers get bit-identical results whatever their
// buffers' alignment.

#include "spikeservo/snn/lif.hpp"
#include "spikeservo/snn/snn_params.hpp"

#include <cmath>

namespace spikeservo::snn::detail {

// out = W in + b, W column-major [rows, cols]. Accumulating whole columns (axpy) vectorises
// across outputs without reassociating any sum.
template <class S>
void affine(const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& w, const S* b, const S* in, S* out) {
  const Eigen::Index rows = w.rows();
  const Eigen::Index cols = w.cols();
  constexpr Eigen::Index B = kAffineBlock;
  for_blocks<B>(rows, [&](Eigen::Index r, Eigen::Index n) {
    Block<S, B> acc = load<B>(b + r, n);
    if (n == B) {
      for (Eigen::Index j = 0; j < cols; ++j) acc += Eigen::Map<const Block<S, B>>(w.data() + j * rows + r) * in[j];
    } else {
      for (Eigen::Index j = 0; j < cols; ++j) acc += load<B>(w.data() + j * rows + r, n) * in[j];
    }
    store(acc, out + r, n);
  });
}

// SiLU as torch computes it on CPU: y / (1 + exp(-y)).
template <class S>
Block<S> silu(const Block<S>& y) {
  return y / (S(1) + (-y).exp());
}

// LayerNorm (biased variance, two passes, as torch.nn.LayerNorm) then SiLU. Writes the
// normalised input nrm, y = gain * nrm + bias and h = silu(y); returns 1 / sqrt(var + eps).
template <class S>
S layer_norm_silu(Eigen::Index count, const S* a, const S* gain, const S* bias, S eps, S* nrm, S* y, S* h) {
  S sum = 0;
  for (Eigen::Index r = 0; r < count; ++r) sum += a[r];
  const S mean = sum / static_cast<S>(count);
  S sq = 0;
  for (Eigen::Index r = 0; r < count; ++r) sq += (a[r] - mean) * (a[r] - mean);
  const S var = sq / static_cast<S>(count);
  const S inv_std = S(1) / std::sqrt(var + eps);
  for_blocks(count, [&](Eigen::Index r, Eigen::Index n) {
    const Block<S> nn = (load(a + r, n) - mean) * inv_std;
    const Block<S> yy = nn * load(gain + r, n) + load(bias + r, n);
    store(nn, nrm + r, n);
    store(yy, y + r, n);
    const Block<S> hh = silu(yy);
    store(hh, h + r, n);
  });
  return inv_std;
}

// u = W_o rbar + b_o and v_cmd = vmax * tanh(u). Neurons with a zero rate are skipped: the readout
// costs one 3-wide accumulation per active neuron (event-driven).
template <class S>
void readout(const Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>& w, const S* b, const Eigen::Matrix<S, 3, 1>& vmax,
             const S* rbar, S* tanh_u, S* v_cmd) {
  S u0 = b[0], u1 = b[1], u2 = b[2];
  const Eigen::Index cols = w.cols();
  const S* col = w.data();
  for (Eigen::Index n = 0; n < cols; ++n, col += 3) {
    const S r = rbar[n];
    if (r == S(0)) continue;
    u0 += col[0] * r;
    u1 += col[1] * r;
    u2 += col[2] * r;
  }
  const S t[3] = {std::tanh(u0), std::tanh(u1), std::tanh(u2)};
  for (int j = 0; j < 3; ++j) {
    tanh_u[j] = t[j];
    v_cmd[j] = vmax[j] * t[j];
  }
}

}  // namespace spikeservo::snn::detail
