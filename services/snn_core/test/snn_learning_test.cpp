// Learning: on a synthetic imitation task (the expert is a known smooth function of the
// observation, see servo_expert), 200 one-update episodes must cut L_bc by at least 10x on
// held-out episodes. The paper's lr 1e-4 is tuned for its 1000 episodes; this test uses 3e-3.
#include "snn_test_support.hpp"
#include "spikeservo/snn/snn_trainer.hpp"

#include <gtest/gtest.h>

namespace spikeservo::snn {
namespace {

using testing::servo_expert;
using testing::servo_obs;

double held_out_bc(const SnnConfig& cfg, const SnnParams<float>& p, const std::vector<SnnBptt<float>::ObsSeq>& obs) {
  SnnBptt<float> e(cfg.model, cfg.training);
  double sum = 0;
  for (const auto& o : obs) {
    e.forward(p, o);
    sum += e.loss(servo_expert<float>(o)).bc;
  }
  return sum / static_cast<double>(obs.size());
}

TEST(SnnLearning, TwoHundredEpisodesCutBehaviouralCloningLossTenfold) {
  SnnConfig cfg;
  cfg.training.optimiser.lr = 3e-3;
  constexpr Eigen::Index kSteps = 200;
  Rng rng(2024);
  std::vector<SnnBptt<float>::ObsSeq> held_out;
  for (int k = 0; k < 8; ++k) held_out.push_back(servo_obs<float>(rng, kSteps));

  SnnTrainer<float> trainer(cfg, SnnParams<float>::pytorch_default(cfg.model, 1));
  const double before = held_out_bc(cfg, trainer.params(), held_out);
  SnnLoss<float> first{}, last{};
  for (int episode = 0; episode < 200; ++episode) {
    const auto o = servo_obs<float>(rng, kSteps);
    const auto loss = trainer.train_episode(o, servo_expert<float>(o));
    ASSERT_TRUE(std::isfinite(loss.total));
    if (episode == 0) first = loss;
    last = loss;
  }
  const double after = held_out_bc(cfg, trainer.params(), held_out);
  std::printf("held-out L_bc %.5f -> %.5f (%.1fx); training loss %.5f -> %.5f, rbar %.3f -> %.3f\n", before, after,
              before / after, first.total, last.total, first.rbar, last.rbar);
  EXPECT_EQ(trainer.episodes(), 200U);
  EXPECT_EQ(trainer.optimiser_state().step, 200U);
  EXPECT_GE(before / after, 10.0);
}

TEST(SnnLearning, TrainingIsDeterministicForASeed) {
  SnnConfig cfg;
  cfg.training.optimiser.lr = 3e-3;
  const auto run = [&] {
    SnnTrainer<float> t(cfg, SnnParams<float>::pytorch_default(cfg.model, 5));
    Rng rng(6);
    for (int e = 0; e < 5; ++e) {
      const auto o = servo_obs<float>(rng, 100);
      t.train_episode(o, servo_expert<float>(o));
    }
    return t.params();
  };
  EXPECT_TRUE(run() == run());
}

TEST(SnnLearning, StreamingEpisodeEqualsTheBatchEpisode) {
  SnnConfig cfg;
  SnnTrainer<float> a(cfg, SnnParams<float>::pytorch_default(cfg.model, 5));
  SnnTrainer<float> b(cfg, SnnParams<float>::pytorch_default(cfg.model, 5));
  Rng rng(7);
  const auto o = servo_obs<float>(rng, 120);
  const auto y = servo_expert<float>(o);
  const auto la = a.train_episode(o, y);
  b.begin_episode();
  for (Eigen::Index t = 0; t < o.cols(); ++t) b.step(o.col(t));
  const auto lb = b.end_episode(y);
  EXPECT_EQ(la.total, lb.total);
  EXPECT_TRUE(a.params() == b.params());
}

}  // namespace
}  // namespace spikeservo::snn
