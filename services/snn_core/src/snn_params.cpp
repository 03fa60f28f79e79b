#include "spikeservo/snn/snn_params.hpp"

#include "spikeservo/common/rng.hpp"

#include <cmath>
#include <cstring>

namespace spikeservo::snn {

std::array<std::array<int, 2>, 8> tensor_shapes(const SnnModelConfig& m) {
  return {{{m.proj_hidden, kObsDim},
           {m.proj_hidden, 0},
           {m.proj_hidden, 0},
           {m.proj_hidden, 0},
           {m.neurons, m.proj_hidden},
           {m.neurons, 0},
           {kCmdDim, m.neurons},
           {kCmdDim, 0}}};
}

template <class S>
SnnParams<S> SnnParams<S>::zeros(const SnnModelConfig& m) {
  SnnParams p;
  p.fc1_weight = Mat::Zero(m.proj_hidden, kObsDim);
  p.fc1_bias = Vec::Zero(m.proj_hidden);
  p.ln_weight = Vec::Zero(m.proj_hidden);
  p.ln_bias = Vec::Zero(m.proj_hidden);
  p.fc2_weight = Mat::Zero(m.neurons, m.proj_hidden);
  p.fc2_bias = Vec::Zero(m.neurons);
  p.readout_weight = Mat::Zero(kCmdDim, m.neurons);
  p.readout_bias = Vec::Zero(kCmdDim);
  return p;
}

namespace {
// torch.nn.Linear.reset_parameters: kaiming_uniform_(a=sqrt(5)) gives the bound
// gain * sqrt(3 / fan_in) with gain = sqrt(2 / (1 + 5)), i.e. 1 / sqrt(fan_in); the bias uses the
// same bound.
template <class Mat, class Vec>
void init_linear(Mat& w, Vec& b, Rng& rng) {
  const double bound = 1.0 / std::sqrt(static_cast<double>(w.cols()));
  for (Eigen::Index r = 0; r < w.rows(); ++r) {  // row-major draw order, as torch fills [out, in]
    for (Eigen::Index c = 0; c < w.cols(); ++c) w(r, c) = static_cast<typename Mat::Scalar>(rng.uniform(-bound, bound));
  }
  for (Eigen::Index r = 0; r < b.size(); ++r) b[r] = static_cast<typename Vec::Scalar>(rng.uniform(-bound, bound));
}
}  // namespace

template <class S>
SnnParams<S> SnnParams<S>::pytorch_default(const SnnModelConfig& m, std::uint64_t seed) {
  SnnParams p = zeros(m);
  Rng rng(seed);
  init_linear(p.fc1_weight, p.fc1_bias, rng);
  p.ln_weight.setOnes();  // torch.nn.LayerNorm: elementwise_affine gain 1, bias 0
  init_linear(p.fc2_weight, p.fc2_bias, rng);
  init_linear(p.readout_weight, p.readout_bias, rng);
  return p;
}

template <class S>
bool SnnParams<S>::matches(const SnnModelConfig& m) const {
  const auto shapes = tensor_shapes(m);
  bool ok = true;
  std::size_t k = 0;
  const auto check = [&](std::string_view, const auto& t) {
    const auto& s = shapes[k++];
    if (s[1] == 0) {
      ok = ok && t.cols() == 1 && t.rows() == s[0];
    } else {
      ok = ok && t.rows() == s[0] && t.cols() == s[1];
    }
  };
  for_each(check, *this);
  return ok;
}

template <class S>
bool SnnParams<S>::same_shapes(const SnnParams& o) const {
  bool ok = true;
  for_each([&](std::string_view, const auto& a, const auto& b) { ok = ok && a.rows() == b.rows() && a.cols() == b.cols(); },
           *this, o);
  return ok;
}

template <class S>
bool SnnParams<S>::all_finite() const {
  bool ok = true;
  for_each([&](std::string_view, const auto& t) { ok = ok && t.allFinite(); }, *this);
  return ok;
}

template <class S>
std::size_t SnnParams<S>::size() const {
  std::size_t n = 0;
  for_each([&](std::string_view, const auto& t) { n += static_cast<std::size_t>(t.size()); }, *this);
  return n;
}

template <class S>
bool SnnParams<S>::operator==(const SnnParams& o) const {
  bool eq = same_shapes(o);
  if (!eq) return false;
  // Bit-level equality: checkpoints must round-trip exactly, and -0.0 == 0.0 would hide a change.
  for_each(
      [&](std::string_view, const auto& a, const auto& b) {
        eq = eq && std::memcmp(a.data(), b.data(), static_cast<std::size_t>(a.size()) * sizeof(S)) == 0;
      },
      *this, o);
  return eq;
}

template struct SnnParams<float>;
template struct SnnParams<double>;

}  // namespace spikeservo::snn
