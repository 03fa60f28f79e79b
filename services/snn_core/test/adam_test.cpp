// Adam as torch.optim.Adam (L2 weight decay in the gradient, bias correction), against a
// two-step update computed by hand from the textbook form
//   g += wd p;  m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2;
//   p -= lr (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps).
#include "snn_test_support.hpp"
#include "spikeservo/snn/adam.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

namespace spikeservo::snn {
namespace {

AdamConfig hand_config() {
  AdamConfig c;
  c.lr = 0.1;
  c.weight_decay = 0.01;
  return c;  // betas 0.9 / 0.999, eps 1e-8: torch's defaults
}

TEST(SnnAdam, TwoStepsMatchTheHandComputedUpdate) {
  std::array<double, 2> p{1.0, -2.0}, m{}, v{};
  const std::array<double, 2> g1{0.5, 0.0}, g2{-0.25, 1.0};
  adam_update<double>(p, g1, m, v, 1, hand_config());
  // Step 1 for p = 1: g = 0.51, m = 0.051, v = 2.601e-4, mhat = 0.51, sqrt(vhat) = 0.51:
  // p = 1 - 0.1 * 0.51 / (0.51 + 1e-8) = 0.9000000019607843.
  EXPECT_NEAR(p[0], 0.9000000019607843, 1e-15);
  EXPECT_NEAR(m[0], 0.051, 1e-16);
  EXPECT_NEAR(v[0], 2.601e-4, 1e-18);
  // A zero gradient still moves p by ~lr through L2 decay (AdamW would move it by lr * wd * p = 0.002).
  EXPECT_NEAR(p[1], -1.900000049999975, 1e-15);
  adam_update<double>(p, g2, m, v, 2, hand_config());
  EXPECT_NEAR(p[0], 0.8712293476231743, 1e-15);
  EXPECT_NEAR(m[0], 0.02180000000196078, 1e-16);
  EXPECT_NEAR(v[0], 3.179208999905493e-4, 1e-18);
  EXPECT_NEAR(p[1], -1.9730331814803037, 1e-15);
  EXPECT_NEAR(m[1], 0.09629999995, 1e-16);
}

TEST(SnnAdam, FloatUpdateTracksDouble) {
  std::array<float, 2> pf{1.0F, -2.0F}, mf{}, vf{};
  std::array<double, 2> pd{1.0, -2.0}, md{}, vd{};
  for (std::uint64_t t = 1; t <= 50; ++t) {
    const double g = std::sin(static_cast<double>(t));
    const std::array<double, 2> gd{g, -0.5 * g};
    const std::array<float, 2> gf{static_cast<float>(gd[0]), static_cast<float>(gd[1])};
    adam_update<float>(pf, gf, mf, vf, t, hand_config());
    adam_update<double>(pd, gd, md, vd, t, hand_config());
  }
  EXPECT_NEAR(pf[0], pd[0], 1e-5);
  EXPECT_NEAR(pf[1], pd[1], 1e-5);
}

TEST(SnnAdam, OptimiserUpdatesEveryTensorAndCountsSteps) {
  const SnnModelConfig m = testing::small_model(3, 4);
  auto params = SnnParams<double>::pytorch_default(m, 1);
  const auto start = params;
  auto grad = SnnParams<double>::zeros(m);
  SnnParams<double>::for_each([](std::string_view, auto& t) { t.setConstant(0.5); }, grad);
  Adam<double> adam(hand_config(), m);
  adam.step(params, grad);
  adam.step(params, grad);
  EXPECT_EQ(adam.state().step, 2U);
  SnnParams<double>::for_each(
      [&](std::string_view name, const auto& after, const auto& before) {
        for (Eigen::Index k = 0; k < after.size(); ++k) {
          std::array<double, 1> p{before.data()[k]}, mm{}, vv{};
          const std::array<double, 1> g{0.5};
          adam_update<double>(p, g, mm, vv, 1, hand_config());
          adam_update<double>(p, g, mm, vv, 2, hand_config());
          ASSERT_EQ(after.data()[k], p[0]) << name << "[" << k << "]";
        }
      },
      params, start);
}

TEST(SnnAdam, RejectsAStateOfTheWrongShapeAndKeepsItsOwn) {
  const SnnModelConfig m = testing::small_model(3, 4);
  Adam<double> adam(AdamConfig{}, m);
  AdamState<double> wrong{SnnParams<double>::zeros(testing::small_model(3, 5)), SnnParams<double>::zeros(testing::small_model(3, 5)), 7};
  EXPECT_THROW(adam.set_state(wrong), std::invalid_argument);
  EXPECT_EQ(adam.state().step, 0U);
  AdamState<double> negative{SnnParams<double>::zeros(m), SnnParams<double>::zeros(m), 3};
  negative.exp_avg_sq.fc1_bias[0] = -1.0;
  EXPECT_THROW(adam.set_state(negative), std::invalid_argument);
}

TEST(SnnAdam, TheRateIsConstantWithoutADecayAndFallsOnAHalfCosineToTheFinalRateWithOne) {
  AdamConfig c;
  c.lr = 1e-3;
  for (std::uint64_t n : {0ULL, 1ULL, 500ULL, 1'000'000ULL}) EXPECT_EQ(c.learning_rate(n), 1e-3) << n;
  c.lr_decay_start_episode = 400;
  c.lr_decay_episodes = 600;
  c.lr_final = 1e-4;
  EXPECT_EQ(c.learning_rate(0), 1e-3);
  EXPECT_EQ(c.learning_rate(400), 1e-3);
  EXPECT_LT(c.learning_rate(401), 1e-3);
  EXPECT_NEAR(c.learning_rate(550), 1e-4 + 0.9e-3 * 0.5 * (1.0 + std::cos(std::numbers::pi / 4.0)), 1e-18);
  EXPECT_NEAR(c.learning_rate(700), 0.55e-3, 1e-18);  // halfway: the mean of lr and lr_final
  EXPECT_NEAR(c.learning_rate(1000), 1e-4, 1e-18);
  EXPECT_EQ(c.learning_rate(5000), c.learning_rate(1000));
  for (std::uint64_t n = 400; n < 1000; ++n) ASSERT_LT(c.learning_rate(n + 1), c.learning_rate(n)) << n;
}

TEST(SnnAdam, EachUpdateTakesTheRateOfItsEpisodeAndARestoredStateResumesTheSchedule) {
  const SnnModelConfig m = testing::small_model(3, 4);
  AdamConfig c = hand_config();
  c.lr_decay_start_episode = 1;
  c.lr_decay_episodes = 3;
  c.lr_final = 0.01;
  auto grad = SnnParams<double>::zeros(m);
  SnnParams<double>::for_each([](std::string_view, auto& t) { t.setConstant(0.5); }, grad);
  const auto start = SnnParams<double>::pytorch_default(m, 1);

  auto through = start;
  Adam<double> adam(c, m);
  for (int k = 0; k < 5; ++k) adam.step(through, grad);

  auto resumed = start;
  Adam<double> first(c, m);
  for (int k = 0; k < 2; ++k) first.step(resumed, grad);
  Adam<double> second(c, m);
  second.set_state(first.state());
  for (int k = 0; k < 3; ++k) second.step(resumed, grad);

  SnnParams<double>::for_each(
      [&](std::string_view name, const auto& a, const auto& b, const auto& s0) {
        for (Eigen::Index k = 0; k < a.size(); ++k) {
          ASSERT_EQ(a.data()[k], b.data()[k]) << name << "[" << k << "]";
          std::array<double, 1> p{s0.data()[k]}, mm{}, vv{};
          const std::array<double, 1> g{0.5};
          for (std::uint64_t t = 1; t <= 5; ++t) {
            AdamConfig at = hand_config();
            at.lr = c.learning_rate(t - 1);
            adam_update<double>(p, g, mm, vv, t, at);
          }
          ASSERT_EQ(a.data()[k], p[0]) << name << "[" << k << "]";
        }
      },
      through, resumed, start);
  // The scheduled run ends elsewhere than one at the constant rate.
  auto constant = start;
  Adam<double> flat(hand_config(), m);
  for (int k = 0; k < 5; ++k) flat.step(constant, grad);
  EXPECT_NE(constant.fc1_bias[0], through.fc1_bias[0]);
}

TEST(SnnAdam, ADecayWithANonPositiveOrRisingFinalRateOrANegativeStartOrLengthIsRefused) {
  AdamConfig c;
  c.lr_final = 0.0;
  EXPECT_THROW(c.validate(config::Checker("optimiser")), config::ConfigError);
  c.lr_final = 1e-5;
  c.lr_decay_episodes = -1;
  EXPECT_THROW(c.validate(config::Checker("optimiser")), config::ConfigError);
  c.lr_decay_episodes = 10;
  EXPECT_NO_THROW(c.validate(config::Checker("optimiser")));
  c.lr_decay_start_episode = -1;
  EXPECT_THROW(c.validate(config::Checker("optimiser")), config::ConfigError);
  c.lr_decay_start_episode = 0;
  c.lr_final = 2.0 * c.lr;  // a "decay" that would raise the rate
  EXPECT_THROW(c.validate(config::Checker("optimiser")), config::ConfigError);
  c.lr_decay_episodes = 0;  // no decay: lr_final is not used
  EXPECT_NO_THROW(c.validate(config::Checker("optimiser")));
}

}  // namespace
}  // namespace spikeservo::snn
