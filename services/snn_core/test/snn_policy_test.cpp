// The streaming policy: bounds, episode reset, determinism, PyTorch-default initialisation, and
// bit-identity with the training forward pass.
#include "snn_test_support.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_policy.hpp"

#include <gtest/gtest.h>

#include <memory>

namespace spikeservo::snn {
namespace {

using testing::random_obs;
using testing::small_model;

template <class S>
std::shared_ptr<const SnnModel<S>> seeded_model(const SnnModelConfig& m, std::uint64_t seed, double fc2_gain = 1.0) {
  auto p = SnnParams<S>::pytorch_default(m, seed);
  p.fc2_weight *= static_cast<S>(fc2_gain);
  p.fc2_bias *= static_cast<S>(fc2_gain);
  return std::make_shared<const SnnModel<S>>(m, std::move(p));
}

TEST(SnnPolicy, RateStaysInZeroOneAndCommandWithinVmaxEvenWhenSaturated) {
  const SnnModelConfig m;
  for (const double gain : {1.0, 20.0}) {  // 20x: most neurons fire every internal step
    SnnParams<float> p = SnnParams<float>::pytorch_default(m, 3);
    p.fc2_weight *= static_cast<float>(gain);
    p.readout_weight *= 50.0F;  // drives tanh into saturation
    SnnPolicy<float> policy(std::make_shared<const SnnModel<float>>(m, p));
    Rng rng(11);
    const auto obs = random_obs<float>(rng, 300, -3.0, 3.0);
    std::uint32_t max_spikes = 0;
    float max_rate = 0;
    for (Eigen::Index t = 0; t < obs.cols(); ++t) {
      const auto s = policy.step(obs.col(t));
      ASSERT_GE(s.rate, 0.0F);
      ASSERT_LE(s.rate, 1.0F);
      ASSERT_LE(s.spikes, static_cast<std::uint32_t>(m.neurons * m.internal_steps));
      ASSERT_EQ(s.rate, static_cast<float>(s.spikes) / static_cast<float>(m.neurons * m.internal_steps));
      for (int j = 0; j < 3; ++j) ASSERT_LE(std::abs(s.v_cmd_mps[j]), static_cast<float>(m.v_max_mps[j])) << "axis " << j;
      ASSERT_TRUE((policy.rates().array() >= 0.0F).all() && (policy.rates().array() <= 1.0F).all());
      max_spikes = std::max(max_spikes, s.spikes);
      max_rate = std::max(max_rate, s.rate);
    }
    EXPECT_GT(max_spikes, 0U) << "the test must exercise spiking";
    if (gain > 1.0) {
      EXPECT_GT(max_rate, 0.5F);
    }
  }
}

TEST(SnnPolicy, ResetStartsAFreshEpisodeIdenticalToANewPolicy) {
  const auto model = seeded_model<float>(SnnModelConfig{}, 5);
  Rng rng(2);
  const auto a = random_obs<float>(rng, 50), b = random_obs<float>(rng, 80);
  SnnPolicy<float> used(model);
  for (Eigen::Index t = 0; t < a.cols(); ++t) used.step(a.col(t));
  ASSERT_GT(used.state().i.cwiseAbs().maxCoeff(), 0.0F);
  used.reset();
  EXPECT_TRUE(used.state().v.isZero(0) && used.state().i.isZero(0));
  SnnPolicy<float> fresh(model);
  for (Eigen::Index t = 0; t < b.cols(); ++t) {
    const auto x = used.step(b.col(t));
    const auto y = fresh.step(b.col(t));
    ASSERT_EQ(x.v_cmd_mps, y.v_cmd_mps) << "step " << t;
    ASSERT_EQ(x.spikes, y.spikes);
  }
}

TEST(SnnPolicy, TheStateCarriesBetweenControlSteps) {
  const auto model = seeded_model<float>(SnnModelConfig{}, 5);
  Rng rng(4);
  const auto o = random_obs<float>(rng, 30);
  SnnPolicy<float> p(model);
  SnnPolicy<float> q(model);
  for (Eigen::Index t = 0; t < 29; ++t) p.step(o.col(t));
  // The same observation from a fresh state gives a different result: the history matters.
  const auto carried = p.step(o.col(29));
  const auto fresh = q.step(o.col(29));
  EXPECT_NE(carried.spikes, fresh.spikes);
}

TEST(SnnPolicy, StreamingPolicyAndTrainingForwardAreBitIdentical) {
  for (const auto& m : {SnnModelConfig{}, small_model(5, 37)}) {
    const auto model = seeded_model<float>(m, 9, 3.0);
    Rng rng(8);
    const auto obs = random_obs<float>(rng, 120);
    SnnPolicy<float> policy(model);
    SnnBptt<float> bptt(m, SnnTrainingConfig{});
    bptt.forward(model->params(), obs);
    std::uint64_t total = 0;
    for (Eigen::Index t = 0; t < obs.cols(); ++t) {
      const auto s = policy.step(obs.col(t));
      ASSERT_EQ(s.v_cmd_mps, Eigen::Vector3f(bptt.commands().col(t))) << "step " << t;
      ASSERT_EQ(s.spikes, bptt.spikes(t));
      ASSERT_EQ(policy.rates(), Eigen::VectorXf(bptt.rates().col(t)));
      total += s.spikes;
    }
    EXPECT_GT(total, 0U);
    EXPECT_EQ(policy.state().v, bptt.state().v);
    EXPECT_EQ(policy.state().i, bptt.state().i);
  }
}

TEST(SnnPolicy, SameSeedSameOutputsAndFloatTracksDouble) {
  const SnnModelConfig m;
  EXPECT_TRUE(SnnParams<float>::pytorch_default(m, 42) == SnnParams<float>::pytorch_default(m, 42));
  EXPECT_FALSE(SnnParams<float>::pytorch_default(m, 42) == SnnParams<float>::pytorch_default(m, 43));
  // Drawn in double then rounded: the float model is the rounded double model.
  EXPECT_TRUE(SnnParams<float>::pytorch_default(m, 42) == SnnParams<double>::pytorch_default(m, 42).cast<float>());

  SnnPolicy<float> f(seeded_model<float>(m, 42));
  SnnPolicy<double> d(seeded_model<double>(m, 42));
  Rng rng(1);
  const auto obs = random_obs<double>(rng, 60);
  double worst = 0;
  int same_spikes = 0;
  for (Eigen::Index t = 0; t < obs.cols(); ++t) {
    const auto sf = f.step(obs.col(t).cast<float>());
    const auto sd = d.step(obs.col(t));
    same_spikes += sf.spikes == sd.spikes ? 1 : 0;
    worst = std::max(worst, (sf.v_cmd_mps.cast<double>() - sd.v_cmd_mps).cwiseAbs().maxCoeff());
  }
  // Float rounding may flip a spike that sits at the threshold, rarely; it cannot change much.
  EXPECT_GE(same_spikes, 55);
  EXPECT_LT(worst, 2e-2);
}

TEST(SnnPolicy, InitialisationFollowsPytorchDefaults) {
  const SnnModelConfig m;
  const auto p = SnnParams<double>::pytorch_default(m, 7);
  const auto within = [](const auto& t, double bound) { return t.cwiseAbs().maxCoeff() <= bound; };
  EXPECT_TRUE(within(p.fc1_weight, 1.0 / std::sqrt(6.0)));
  EXPECT_TRUE(within(p.fc1_bias, 1.0 / std::sqrt(6.0)));
  EXPECT_TRUE(within(p.fc2_weight, 1.0 / 8.0));
  EXPECT_TRUE(within(p.fc2_bias, 1.0 / 8.0));
  EXPECT_TRUE(within(p.readout_weight, 1.0 / std::sqrt(128.0)));
  EXPECT_TRUE(p.ln_weight.isOnes(0) && p.ln_bias.isZero(0));
  // U(-b, b) has variance b^2 / 3: 8192 draws pin it to a few percent.
  const double var = p.fc2_weight.array().square().mean();
  EXPECT_NEAR(var, (1.0 / 64.0) / 3.0, 0.05 * (1.0 / 64.0) / 3.0);
  EXPECT_NEAR(p.fc2_weight.mean(), 0.0, 0.005);
}

TEST(SnnPolicy, SwappingWeightsKeepsTheStateAndANewSizeResetsIt) {
  const SnnModelConfig m;
  SnnPolicy<float> policy(seeded_model<float>(m, 1));
  Rng rng(3);
  const auto o = random_obs<float>(rng, 10);
  for (Eigen::Index t = 0; t < 10; ++t) policy.step(o.col(t));
  const Eigen::VectorXf v = policy.state().v;
  policy.set_model(seeded_model<float>(m, 2));
  EXPECT_EQ(policy.state().v, v);
  policy.set_model(seeded_model<float>(small_model(8, 16), 2));
  EXPECT_EQ(policy.state().v.size(), 16);
  EXPECT_TRUE(policy.state().v.isZero(0));
}

TEST(SnnPolicy, ModelRejectsWrongShapesAndNonFiniteWeights) {
  const SnnModelConfig m;
  auto p = SnnParams<float>::pytorch_default(m, 1);
  EXPECT_THROW(SnnModel<float>(small_model(), p), std::invalid_argument);
  p.fc2_weight(3, 4) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(SnnModel<float>(m, p), std::invalid_argument);
}

TEST(SnnConfig, DefaultsAreThePapersAndBadValuesNameTheKey) {
  const SnnConfig c;
  EXPECT_EQ(c.model.neurons, 128);
  EXPECT_EQ(c.model.internal_steps, 8);
  EXPECT_DOUBLE_EQ(c.model.v_th, 0.3);
  EXPECT_DOUBLE_EQ(c.model.tau_mem_inv_per_s, 10.0);
  EXPECT_DOUBLE_EQ(c.model.tau_syn_inv_per_s, 5.0);
  EXPECT_DOUBLE_EQ(c.model.surrogate_alpha, 100.0);
  EXPECT_EQ(c.model.v_max_mps, Eigen::Vector3d(0.35, 0.35, 0.25));
  EXPECT_EQ(c.training.truncation_steps, 20);
  EXPECT_EQ(c.training.loss.bc_axis_weights, Eigen::Vector3d(1, 6, 3));
  EXPECT_DOUBLE_EQ(c.training.optimiser.lr, 1e-4);
  EXPECT_DOUBLE_EQ(c.training.optimiser.weight_decay, 1e-6);
  EXPECT_NO_THROW(config::from_yaml<SnnConfig>(YAML::Load("model: {v_th: 0.5}"), "snn.yaml"));
  try {
    config::from_yaml<SnnConfig>(YAML::Load("training: {loss: {rate_low: 0.3, rate_high: 0.2}}"), "snn.yaml");
    FAIL() << "expected a ConfigError";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("training.loss.rate_high"), std::string::npos) << e.what();
  }
  EXPECT_THROW(config::from_yaml<SnnConfig>(YAML::Load("model: {neurons: 0}"), "snn.yaml"), config::ConfigError);
  EXPECT_THROW(config::from_yaml<SnnConfig>(YAML::Load("model: {v_thresh: 0.5}"), "snn.yaml"), config::ConfigError);
}

}  // namespace
}  // namespace spikeservo::snn
