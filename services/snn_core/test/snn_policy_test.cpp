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

SnnModelConfig with_leaky_output(SnnModelConfig m, double decay) {
  m.output_decay = decay;
  return m;
}

SnnModelConfig primed(SnnModelConfig m, int prime_steps) {
  m.prime_steps = prime_steps;
  m.output_stages = 3;
  m.output_decay = 0.75;
  return m;
}

TEST(SnnPolicy, StreamingPolicyAndTrainingForwardAreBitIdentical) {
  for (const auto& m : {SnnModelConfig{}, small_model(5, 37), with_leaky_output(SnnModelConfig{}, 0.0),
                        primed(SnnModelConfig{}, 30)}) {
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
    EXPECT_EQ(policy.state().output, bptt.state().output);
  }
}

// Priming is the first observation held for prime_steps control steps with their commands unseen:
// a primed episode's step t is an unprimed episode's step prime_steps + t, after that prefix, bit
// for bit. And reset() primes again, on the next episode's own first observation.
TEST(SnnPolicy, APrimedEpisodeFliesAsAnUnprimedOneAfterItsFirstObservationHeldForPrimeSteps) {
  constexpr int kPrime = 40;
  const SnnModelConfig m = primed(SnnModelConfig{}, kPrime);
  SnnModelConfig from_rest = m;
  from_rest.prime_steps = 0;
  const auto params = seeded_model<float>(m, 9, 3.0)->params();
  const auto model = std::make_shared<const SnnModel<float>>(m, params);
  const auto rest_model = std::make_shared<const SnnModel<float>>(from_rest, params);
  Rng rng(6);
  SnnPolicy<float> policy(model);
  for (int episode = 0; episode < 2; ++episode) {
    const auto obs = random_obs<float>(rng, 60);
    SnnPolicy<float> reference(rest_model);
    for (int k = 0; k < kPrime; ++k) (void)reference.step(obs.col(0));
    policy.reset();
    std::uint64_t spikes = 0;
    for (Eigen::Index t = 0; t < obs.cols(); ++t) {
      const auto a = policy.step(obs.col(t));
      const auto b = reference.step(obs.col(t));
      ASSERT_EQ(a.v_cmd_mps, b.v_cmd_mps) << "episode " << episode << " step " << t;
      ASSERT_EQ(a.spikes, b.spikes);
      spikes += a.spikes;
    }
    EXPECT_GT(spikes, 0U);
  }
  // And priming changes the start: from rest, the first command differs.
  const auto obs = random_obs<float>(rng, 1);
  SnnPolicy<float> a(model), b(rest_model);
  EXPECT_NE(a.step(obs.col(0)).v_cmd_mps, b.step(obs.col(0)).v_cmd_mps);
}

TEST(SnnPolicy, LeakyOutputIsAFirstOrderFilterOfThePapersReadout) {
  // The same weights with d = 0 (the paper's readout) and d = 0.8: the leaky command must be
  // v_t = 0.8 v_{t-1} + 0.2 raw_t from v_{-1} = 0, and the spikes must not change (the filter sits
  // after the LIF layer).
  const SnnModelConfig paper = with_leaky_output(SnnModelConfig{}, 0.0);
  const auto raw_model = seeded_model<double>(paper, 12, 3.0);
  const auto leaky_model = std::make_shared<const SnnModel<double>>(with_leaky_output(paper, 0.8), raw_model->params());
  SnnPolicy<double> raw(raw_model), leaky(leaky_model);
  Rng rng(12);
  const auto obs = random_obs<double>(rng, 80);
  Eigen::Vector3d expect = Eigen::Vector3d::Zero();
  double raw_jerk = 0, leaky_jerk = 0;
  Eigen::Vector3d r1 = Eigen::Vector3d::Zero(), r2 = r1, l1 = r1, l2 = r1;
  for (Eigen::Index t = 0; t < obs.cols(); ++t) {
    const auto a = raw.step(obs.col(t));
    const auto b = leaky.step(obs.col(t));
    ASSERT_EQ(a.spikes, b.spikes) << "step " << t;
    expect = 0.8 * expect + 0.2 * a.v_cmd_mps;
    ASSERT_LT((b.v_cmd_mps - expect).cwiseAbs().maxCoeff(), 1e-12) << "step " << t;
    ASSERT_TRUE((b.v_cmd_mps.cwiseAbs().array() <= paper.v_max_mps.array()).all());
    if (t >= 2) {
      raw_jerk += (a.v_cmd_mps - 2 * r1 + r2).norm();
      leaky_jerk += (b.v_cmd_mps - 2 * l1 + l2).norm();
    }
    r2 = r1, r1 = a.v_cmd_mps, l2 = l1, l1 = b.v_cmd_mps;
  }
  EXPECT_LT(leaky_jerk, 0.5 * raw_jerk) << "random inputs: the filter must smooth the command";
  leaky.reset();
  EXPECT_TRUE(leaky.state().output.isZero(0));
}

// A readout bound above the expert's limit with the command clipped to it: the flown command is
// the unclipped one clamped per axis, and the filter runs on unclipped values, so the two policies
// never drift apart. An axis whose limit is 0 is not clipped.
TEST(SnnPolicy, ACommandLimitClipsOnlyTheFlownCommandAndLeavesTheFilterStateAlone) {
  SnnModelConfig wide;
  wide.v_max_mps = Eigen::Vector3d(0.5, 0.5, 0.35);
  SnnModelConfig limited = wide;
  limited.command_limit_mps = Eigen::Vector3d(0.35, 0.0, 0.25);
  auto params = SnnParams<float>::pytorch_default(wide, 21);
  params.readout_weight *= 30.0F;  // drive the readout past the limit
  SnnPolicy<float> free_policy(std::make_shared<const SnnModel<float>>(wide, params));
  SnnPolicy<float> clipped(std::make_shared<const SnnModel<float>>(limited, params));
  Rng rng(21);
  const auto obs = random_obs<float>(rng, 200, -2.0, 2.0);
  int beyond = 0;
  for (Eigen::Index t = 0; t < obs.cols(); ++t) {
    const auto a = free_policy.step(obs.col(t));
    const auto b = clipped.step(obs.col(t));
    ASSERT_EQ(a.spikes, b.spikes);
    ASSERT_EQ(b.v_cmd_mps[0], std::clamp(a.v_cmd_mps[0], -0.35F, 0.35F)) << "step " << t;
    ASSERT_EQ(b.v_cmd_mps[1], a.v_cmd_mps[1]) << "limit 0: not clipped";
    ASSERT_EQ(b.v_cmd_mps[2], std::clamp(a.v_cmd_mps[2], -0.25F, 0.25F)) << "step " << t;
    ASSERT_TRUE(b.v_cmd_mps.cwiseAbs().maxCoeff() <= 0.5F);
    ASSERT_EQ(free_policy.state().output, clipped.state().output);
    beyond += std::abs(a.v_cmd_mps[0]) > 0.35F ? 1 : 0;
  }
  EXPECT_GT(beyond, 20) << "the test must drive the command past the limit";
  EXPECT_THROW(config::from_yaml<SnnConfig>(YAML::Load("model: {command_limit_mps: [0.35, -1, 0]}"), "snn.yaml"),
               config::ConfigError);
  EXPECT_EQ(SnnModelConfig{}.command_limit_mps, Eigen::Vector3d::Zero()) << "the paper's: no clip but v_max";
}

TEST(SnnPolicy, TwoLeakyStagesAreTwoFiltersInSeriesAndSmoothMoreThanOne) {
  const SnnModelConfig paper = with_leaky_output(SnnModelConfig{}, 0.0);
  SnnModelConfig two = with_leaky_output(paper, 0.7);
  two.output_stages = 2;
  const auto raw_model = seeded_model<double>(paper, 13, 3.0);
  SnnPolicy<double> raw(raw_model);
  SnnPolicy<double> one(std::make_shared<const SnnModel<double>>(with_leaky_output(paper, 0.7), raw_model->params()));
  SnnPolicy<double> series(std::make_shared<const SnnModel<double>>(two, raw_model->params()));
  Rng rng(13);
  const auto obs = random_obs<double>(rng, 120);
  Eigen::Vector3d y1 = Eigen::Vector3d::Zero(), y2 = y1;
  std::array<double, 2> jerk{0, 0};
  std::array<Eigen::Vector3d, 2> p1{y1, y1}, p2{y1, y1};
  for (Eigen::Index t = 0; t < obs.cols(); ++t) {
    const auto c = raw.step(obs.col(t)).v_cmd_mps;
    y1 = 0.7 * y1 + 0.3 * c;
    y2 = 0.7 * y2 + 0.3 * y1;
    const auto a = one.step(obs.col(t)).v_cmd_mps;
    const auto b = series.step(obs.col(t)).v_cmd_mps;
    ASSERT_LT((a - y1).cwiseAbs().maxCoeff(), 1e-12) << "step " << t;
    ASSERT_LT((b - y2).cwiseAbs().maxCoeff(), 1e-12) << "step " << t;
    if (t >= 2) {
      jerk[0] += (a - 2 * p1[0] + p2[0]).norm();
      jerk[1] += (b - 2 * p1[1] + p2[1]).norm();
    }
    p2 = p1, p1 = {a, b};
  }
  EXPECT_LT(jerk[1], 0.6 * jerk[0]) << "the second stage attenuates the step-to-step noise further";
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
  EXPECT_DOUBLE_EQ(c.model.output_decay, 0.8) << "the project's leaky output (the paper's readout is d = 0)";
  EXPECT_EQ(c.model.output_stages, 1);
  EXPECT_THROW(config::from_yaml<SnnConfig>(YAML::Load("model: {output_stages: 5}"), "snn.yaml"), config::ConfigError);
  EXPECT_EQ(c.model.prime_steps, 0) << "the paper starts from rest";
  EXPECT_NO_THROW(config::from_yaml<SnnConfig>(YAML::Load("model: {prime_steps: 1000}"), "snn.yaml"));
  for (const char* bad : {"model: {prime_steps: -1}", "model: {prime_steps: 1001}"}) {
    try {
      config::from_yaml<SnnConfig>(YAML::Load(bad), "snn.yaml");
      FAIL() << bad << " must be refused";
    } catch (const config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("model.prime_steps"), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(c.training.loss.rate_penalty, "episode") << "paper eq. 12";
  EXPECT_THROW(config::from_yaml<SnnConfig>(YAML::Load("model: {output_decay: 1.0}"), "snn.yaml"), config::ConfigError);
  try {
    config::from_yaml<SnnConfig>(YAML::Load("training: {loss: {rate_penalty: steps}}"), "snn.yaml");
    FAIL() << "expected a ConfigError";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("training.loss.rate_penalty"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'steps'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace spikeservo::snn
