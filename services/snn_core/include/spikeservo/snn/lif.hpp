#pragma once
// The LIF layer with the semantics of Norse's LIFCell (norse/torch/functional/lif.py,
// lif_feed_forward_step as in current Norse; some older versions added the input after the decay)
// and its backward pass with the SuperSpike surrogate. One control step is
// T internal steps with the same input current x; the order of operations follows Norse's code
// exactly, so float results agree with it to rounding:
//
//   i1  = i + x                              (the input jumps into the current first)
//   vd  = v + a * ((v_leak - v) + i1)        (a = dt * tau_mem_inv; the old v with the new current)
//   i'  = i1 + (-b) * i1                     (b = dt * tau_syn_inv; Norse writes di = -dt*tau*i1)
//   z   = H(vd - v_th),  H(u) = 1 if u > 0 else 0
//   v'  = (1 - z) * vd + z * v_reset         (z is not detached: the gradient flows through it)
//
// Kernels run over neurons in blocks of kBlock with fixed-size Eigen arrays, so every neuron sees
// exactly the same arithmetic whatever its position or the buffer's alignment; a partial last
// block is computed zero-padded. That makes the streaming policy and the training forward pass
// bit-identical.

#include "spikeservo/snn/snn_config.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <cstring>

namespace spikeservo::snn {

template <class S>
struct LifConstants {
  S a{};        // dt * tau_mem_inv
  S neg_b{};    // -dt * tau_syn_inv, as Norse forms it
  S v_th{};
  S v_leak{};
  S v_reset{};
  S alpha{};    // SuperSpike sharpness
  int steps = 1;  // T

  // Formed as Norse forms them from its tensor parameters: dt * p.tau_mem_inv and
  // -dt * p.tau_syn_inv evaluated in S (in float, fl(fl(0.001) * 10) = 0.0100000007, one ulp
  // above fl(0.01)).
  static LifConstants from(const SnnModelConfig& m) {
    LifConstants c;
    c.a = static_cast<S>(m.dt_s) * static_cast<S>(m.tau_mem_inv_per_s);
    c.neg_b = static_cast<S>(-m.dt_s) * static_cast<S>(m.tau_syn_inv_per_s);
    c.v_th = static_cast<S>(m.v_th);
    c.v_leak = static_cast<S>(m.v_leak);
    c.v_reset = static_cast<S>(m.v_reset);
    c.alpha = static_cast<S>(m.surrogate_alpha);
    c.steps = m.internal_steps;
    return c;
  }
};

// SuperSpike surrogate dz/du = 1 / (alpha |u| + 1)^2 (Zenke & Ganguli 2018), as corrected after
// Norse v1.1.0 (which dropped alpha); u = v_dec - v_th.
template <class S>
S superspike_surrogate(S u, S alpha) {
  const S d = alpha * std::abs(u) + S(1);
  return S(1) / (d * d);
}

// The spike nonlinearity of the forward pass. Production uses the Heaviside step. For gradient
// verification only, Smooth replaces it with z = offset + u / (1 + alpha |u|), whose exact
// derivative is the SuperSpike surrogate: finite differences can then check every backward
// formula, since the real forward pass is flat almost everywhere and its true gradient through z
// is zero.
enum class SpikeForward { Heaviside, Smooth };

namespace detail {

// Neurons per block. Eight floats are two SSE registers per array, so the LIF recursion (state,
// input, spike count and temporaries) stays in the 16 registers of x86-64's baseline; the
// projection's accumulators use kAffineBlock.
inline constexpr Eigen::Index kBlock = 8;
inline constexpr Eigen::Index kAffineBlock = 16;

template <class S, Eigen::Index B = kBlock>
using Block = Eigen::Array<S, B, 1>;

// H(u) as exact 0.0 / 1.0 from a packet compare and a bitwise and: Eigen's bool-to-float cast is
// not vectorised, and with it the LIF step was half scalar. (Packet types such as __m128 carry
// attributes GCC warns about as template arguments; Eigen silences the same warning internally.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wignored-attributes"
template <class S, Eigen::Index B = kBlock>
struct HeavisideSpike {
  [[gnu::always_inline]] Block<S, B> operator()(const Block<S, B>& u) const {
    using Packet = typename Eigen::internal::packet_traits<S>::type;
    constexpr Eigen::Index W = Eigen::internal::packet_traits<S>::size;
    Block<S, B> z;
    if constexpr (B % W == 0) {
      const Packet one = Eigen::internal::pset1<Packet>(S(1));
      for (Eigen::Index k = 0; k < B; k += W) {
        const Packet uk = Eigen::internal::ploadu<Packet>(u.data() + k);
        const Packet above = Eigen::internal::pcmp_lt(Eigen::internal::pzero(uk), uk);
        Eigen::internal::pstoreu(z.data() + k, Eigen::internal::pand(above, one));
      }
    } else {
      for (Eigen::Index k = 0; k < B; ++k) z[k] = u[k] > S(0) ? S(1) : S(0);
    }
    return z;
  }
};
#pragma GCC diagnostic pop

template <class S, Eigen::Index B = kBlock>
struct SmoothSpike {
  S alpha;
  S offset;
  Block<S, B> operator()(const Block<S, B>& u) const { return offset + u / (S(1) + alpha * u.abs()); }
};

// Calls body(r0, n) for each block of B neurons, n = B except possibly the last.
template <Eigen::Index B = kBlock, class F>
[[gnu::always_inline]] inline void for_blocks(Eigen::Index count, F&& body) {
  for (Eigen::Index r = 0; r < count; r += B) body(r, std::min(B, count - r));
}

template <Eigen::Index B = kBlock, class S>
[[gnu::always_inline]] inline Block<S, B> load(const S* p, Eigen::Index n) {
  if (n == B) return Eigen::Map<const Block<S, B>>(p);
  Block<S, B> b = Block<S, B>::Zero();
  std::copy(p, p + n, b.data());
  return b;
}

template <class Blk>
[[gnu::always_inline]] inline void store(const Blk& b, typename Blk::Scalar* p, Eigen::Index n) {
  if (n == Blk::RowsAtCompileTime) {
    Eigen::Map<Blk> dst(p);
    dst = b;
  } else {
    std::copy(b.data(), b.data() + n, p);
  }
}

// One control step of `count` neurons: T internal steps with input x. Updates v and i in place,
// writes the rate rbar = (sum_k z) / T, and, if vd_record is given, v_dec of internal step k at
// vd_record + k * count. Returns the total spike count (sum of z).
template <class S, class Spike>
S lif_forward(const LifConstants<S>& c, const Spike& spike, Eigen::Index count, const S* x, S* v, S* i, S* rbar,
              S* vd_record) {
  S total = 0;
  for_blocks(count, [&](Eigen::Index r, Eigen::Index n) {
    Block<S> vv = load(v + r, n);
    Block<S> ii = load(i + r, n);
    const Block<S> xx = load(x + r, n);
    Block<S> zsum = Block<S>::Zero();
    for (int k = 0; k < c.steps; ++k) {
      const Block<S> i1 = ii + xx;
      const Block<S> vd = vv + c.a * ((c.v_leak - vv) + i1);
      ii = i1 + c.neg_b * i1;
      const Block<S> z = spike(vd - c.v_th);
      vv = (S(1) - z) * vd + z * c.v_reset;
      zsum += z;
      if (vd_record != nullptr) store(vd, vd_record + k * count + r, n);
    }
    store(vv, v + r, n);
    store(ii, i + r, n);
    const Block<S> rate = zsum / static_cast<S>(c.steps);
    store(rate, rbar + r, n);
    total += zsum.head(n).sum();
  });
  return total;
}

// The adjoint of lif_forward for one control step, run backwards over its internal steps.
// dz: dL/dz_k from outside the LIF recursion (the same for every k: (dL/drbar) / T). gv, gi: on
// entry dL/d(v, i) leaving the control step, on exit dL/d(v, i) entering it. gx: dL/dx, written.
template <class S, class Spike>
void lif_backward(const LifConstants<S>& c, const Spike& spike, Eigen::Index count, const S* vd_record, const S* dz,
                  S* gv, S* gi, S* gx) {
  const S one_minus_a = S(1) - c.a;
  const S one_minus_b = S(1) + c.neg_b;
  for_blocks(count, [&](Eigen::Index r, Eigen::Index n) {
    Block<S> gvv = load(gv + r, n);
    Block<S> gii = load(gi + r, n);
    const Block<S> dzz = load(dz + r, n);
    Block<S> gxx = Block<S>::Zero();
    for (int k = c.steps - 1; k >= 0; --k) {
      const Block<S> vd = load(vd_record + k * count + r, n);
      const Block<S> u = vd - c.v_th;
      const Block<S> z = spike(u);
      const Block<S> d = c.alpha * u.abs() + S(1);
      const Block<S> surrogate = S(1) / (d * d);
      // v' = (1 - z) vd + z v_reset: through vd directly and through z(vd).
      const Block<S> gz = dzz + gvv * (c.v_reset - vd);
      const Block<S> gvd = gvv * (S(1) - z) + gz * surrogate;
      // i' = (1 - b) i1 and vd = (1 - a) v + a (v_leak + i1); i1 = i + x.
      const Block<S> gi1 = gii * one_minus_b + gvd * c.a;
      gvv = gvd * one_minus_a;
      gii = gi1;
      gxx += gi1;
    }
    store(gvv, gv + r, n);
    store(gii, gi + r, n);
    store(gxx, gx + r, n);
  });
}

}  // namespace detail
}  // namespace spikeservo::snn
