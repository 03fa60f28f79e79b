// Hand-computed single-neuron sequences of the LIF layer (Norse LIFCell semantics):
// a = dt tau_mem_inv = 0.01, b = dt tau_syn_inv = 0.005, v_th = 0.3.
#include "snn_test_support.hpp"
#include "spikeservo/snn/lif.hpp"
#include "spikeservo/snn/snn_policy.hpp"

#include <gtest/gtest.h>

#include <memory>

namespace spikeservo::snn {
namespace {

struct OneNeuron {
  explicit OneNeuron(SnnModelConfig m = {}) : c(LifConstants<double>::from(m)) {}
  LifConstants<double> c;
  double v = 0, i = 0, rbar = 0;
  std::vector<double> vd;
  // One control step with input x; returns the spike count.
  double step(double x) {
    vd.assign(static_cast<std::size_t>(c.steps), 0.0);
    return detail::lif_forward(c, detail::HeavisideSpike<double>{}, 1, &x, &v, &i, &rbar, vd.data());
  }
};

TEST(SnnLif, ConstantInputSpikesAtTheThirdInternalStepThenEveryStep) {
  OneNeuron n;
  const double spikes = n.step(10.0);
  // k=1: i1 = 10, vd = 0.01 * 10 = 0.1, i = 9.95
  // k=2: i1 = 19.95, vd = 0.1 + 0.01 (19.95 - 0.1) = 0.2985, i = 19.85025
  // k=3: i1 = 29.85025, vd = 0.2985 + 0.01 (29.85025 - 0.2985) = 0.5940175 > 0.3: spike, v = 0
  // k=4: i1 = 29.70099875 + 10, vd = 0.3970099875: spike; from here on i1 > 30 spikes every step.
  EXPECT_NEAR(n.vd[0], 0.1, 1e-15);
  EXPECT_NEAR(n.vd[1], 0.2985, 1e-15);
  EXPECT_NEAR(n.vd[2], 0.5940175, 1e-15);
  EXPECT_NEAR(n.vd[3], 0.3970099875, 1e-15);
  EXPECT_EQ(spikes, 6.0);
  EXPECT_DOUBLE_EQ(n.rbar, 6.0 / 8.0);
  EXPECT_EQ(n.v, 0.0) << "the last internal step spiked, so v was reset";
}

TEST(SnnLif, SpikeResetsToVResetAndTheResetValueDelaysTheNextSpike) {
  SnnModelConfig m;
  m.v_reset = -0.1;
  m.internal_steps = 5;
  OneNeuron n(m);
  n.step(10.0);
  // Spike at k=3 resets v to -0.1; k=4: vd = -0.1 + 0.01 (0.1 + 39.70099875) = 0.2980099875 < v_th,
  // where v_reset = 0 would have spiked (0.397); k=5: vd = 0.2980099875 + 0.01 (49.50249375625 -
  // 0.2980099875) = 0.7900548251875: spike.
  EXPECT_NEAR(n.vd[2], 0.5940175, 1e-15);
  EXPECT_NEAR(n.vd[3], 0.2980099875, 1e-14);
  EXPECT_NEAR(n.vd[4], 0.7900548251875, 1e-14);
  EXPECT_DOUBLE_EQ(n.rbar, 2.0 / 5.0);
  EXPECT_EQ(n.v, -0.1);
}

TEST(SnnLif, CurrentDecaysByOneMinusBEveryInternalStepWithoutInput) {
  OneNeuron n;
  n.i = 2.0;
  n.step(0.0);
  EXPECT_NEAR(n.i, 2.0 * std::pow(0.995, 8), 1e-14);
  // The membrane integrates the decaying current and leaks: vd_1 = 0.01 * 2, vd_2 = 0.02 + 0.01 (1.99 - 0.02).
  EXPECT_NEAR(n.vd[0], 0.02, 1e-16);
  EXPECT_NEAR(n.vd[1], 0.0397, 1e-16);
  EXPECT_EQ(n.rbar, 0.0);
}

TEST(SnnLif, MembraneLeaksTowardVLeak) {
  SnnModelConfig m;
  m.v_leak = 0.1;
  OneNeuron n(m);
  n.v = 0.2;
  n.step(0.0);
  EXPECT_NEAR(n.v, 0.1 + 0.1 * std::pow(0.99, 8), 1e-15);
}

// Through the public policy: one neuron whose input current is fc2.bias (every weight zero).
std::shared_ptr<const SnnModel<double>> constant_input_model(double x, int internal_steps) {
  SnnModelConfig m = testing::small_model(1, 1);
  m.internal_steps = internal_steps;
  auto p = SnnParams<double>::zeros(m);
  p.ln_weight.setOnes();
  p.fc2_bias[0] = x;
  p.readout_weight(0, 0) = 1.0;
  return std::make_shared<const SnnModel<double>>(m, p);
}

TEST(SnnLif, StateCarriesAcrossControlSteps) {
  SnnPolicy<double> policy(constant_input_model(10.0, 2));
  // T = 2: internal steps 1, 2 stay below threshold (0.1, 0.2985); the next control step continues
  // from that state and spikes at internal steps 3 and 4, as one long run would.
  EXPECT_EQ(policy.step(ObsVec<double>::Zero()).spikes, 0U);
  EXPECT_NEAR(policy.state().v[0], 0.2985, 1e-15);
  EXPECT_NEAR(policy.state().i[0], 19.85025, 1e-13);
  const auto second = policy.step(ObsVec<double>::Zero());
  EXPECT_EQ(second.spikes, 2U);
  EXPECT_DOUBLE_EQ(second.rate, 1.0);
  EXPECT_DOUBLE_EQ(second.v_cmd_mps.x(), 0.35 * std::tanh(1.0));
  // A fresh episode starts from v = i = 0 again.
  policy.reset();
  EXPECT_EQ(policy.state().v[0], 0.0);
  EXPECT_EQ(policy.state().i[0], 0.0);
  EXPECT_EQ(policy.step(ObsVec<double>::Zero()).spikes, 0U);
}

TEST(SnnLif, FloatFollowsTheSameHandComputedSequence) {
  SnnPolicy<float> policy(std::make_shared<const SnnModel<float>>(constant_input_model(10.0, 8)->config(),
                                                                  constant_input_model(10.0, 8)->params().cast<float>()));
  EXPECT_EQ(policy.step(ObsVec<float>::Zero()).spikes, 6U);
  EXPECT_EQ(policy.step(ObsVec<float>::Zero()).spikes, 8U);
}

TEST(SnnLif, SuperSpikeSurrogateIsOneOverAlphaAbsUPlusOneSquared) {
  EXPECT_DOUBLE_EQ(superspike_surrogate(0.0, 100.0), 1.0);
  EXPECT_DOUBLE_EQ(superspike_surrogate(0.01, 100.0), 0.25);
  EXPECT_DOUBLE_EQ(superspike_surrogate(-0.01, 100.0), 0.25);
  EXPECT_DOUBLE_EQ(superspike_surrogate(0.03, 100.0), 1.0 / 16.0);
  // Norse v1.1.0's typo would give 1 / (|u| + 1)^2, i.e. ~0.98 at u = 0.01.
  EXPECT_LT(superspike_surrogate(0.01, 100.0), 0.5);
}

TEST(SnnLif, BackwardOfOneInternalStepMatchesTheChainRuleByHand) {
  SnnModelConfig m;
  m.internal_steps = 1;
  const auto c = LifConstants<double>::from(m);
  // From v = 0.25, i = 6, x = 1: i1 = 7, vd = 0.25 + 0.01 (-0.25 + 7) = 0.3175 > v_th: z = 1.
  double v = 0.25, i = 6.0, x = 1.0, rbar = 0, vd = 0;
  detail::lif_forward(c, detail::HeavisideSpike<double>{}, 1, &x, &v, &i, &rbar, &vd);
  ASSERT_NEAR(vd, 0.3175, 1e-15);
  // Upstream: dL/dv' = 2, dL/di' = 3, dL/dz = 0.5. By hand, with s = 1 / (100 * 0.0175 + 1)^2:
  //   gz  = 0.5 + 2 (v_reset - vd) = 0.5 - 0.635 = -0.135
  //   gvd = 2 (1 - z) + gz s = -0.135 s
  //   gi1 = 3 (1 - b) + 0.01 gvd;   dL/dv = 0.99 gvd;   dL/di = dL/dx = gi1
  const double s = 1.0 / ((1.75 + 1.0) * (1.75 + 1.0));
  const double gvd = -0.135 * s;
  double gv = 2.0, gi = 3.0, gx = 0.0;
  const double dz = 0.5;
  detail::lif_backward(c, detail::HeavisideSpike<double>{}, 1, &vd, &dz, &gv, &gi, &gx);
  EXPECT_NEAR(gv, 0.99 * gvd, 1e-15);
  EXPECT_NEAR(gi, 3.0 * 0.995 + 0.01 * gvd, 1e-15);
  EXPECT_NEAR(gx, 3.0 * 0.995 + 0.01 * gvd, 1e-15);
}

}  // namespace
}  // namespace spikeservo::snn
