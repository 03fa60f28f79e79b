// Inference must not allocate per control step. Allocations are counted by
// the malloc interposer of test/support/alloc_counter.hpp.
#include "snn_test_support.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_policy.hpp"
#include "spikeservo/snn/snn_trainer.hpp"

#include "alloc_counter.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <vector>

namespace spikeservo::snn {
namespace {

using Counting = spikeservo::testing::AllocationCounter;

TEST(SnnAlloc, TheCounterSeesAllocations) {
  Counting c;
  auto v = std::make_unique<std::vector<int>>(100);
  void* volatile p = std::malloc(10);  // volatile: the compiler may not elide the pair
  std::free(p);
  EXPECT_GE(c.stop(), 3);
}

TEST(SnnAlloc, InferenceStepAndResetNeverAllocate) {
  SnnModelConfig m;
  m.prime_steps = 50;  // the first step of each episode primes the state
  m.output_stages = 3;
  SnnPolicy<float> policy(std::make_shared<const SnnModel<float>>(m, SnnParams<float>::pytorch_default(m, 1)));
  Rng rng(1);
  const auto obs = testing::random_obs<float>(rng, 600);
  std::uint64_t spikes = 0;
  Counting c;
  for (int episode = 0; episode < 3; ++episode) {
    policy.reset();
    for (Eigen::Index t = 0; t < obs.cols(); ++t) spikes += policy.step(obs.col(t)).spikes;
  }
  EXPECT_EQ(c.stop(), 0);
  EXPECT_GT(spikes, 0U);
}

TEST(SnnAlloc, TrainingForwardStepsDoNotAllocateOnceReserved) {
  SnnConfig cfg;
  cfg.model.prime_steps = 50;
  SnnBptt<float> engine(cfg.model, cfg.training);
  engine.reserve(600);
  const auto params = SnnParams<float>::pytorch_default(cfg.model, 1);
  Rng rng(2);
  const auto obs = testing::random_obs<float>(rng, 600);
  const auto y = testing::random_targets<float>(rng, 600);
  SnnParams<float> grad = SnnParams<float>::zeros(cfg.model);
  engine.forward(params, obs);  // first episode: boundary states sized
  engine.backward(y, grad);
  Counting c;
  engine.begin_episode(params);
  for (Eigen::Index t = 0; t < obs.cols(); ++t) engine.step(obs.col(t));
  EXPECT_EQ(c.stop(), 0);
  // The backward pass may allocate Eigen's GEMM blocking space once per product; report it.
  Counting b;
  engine.backward(y, grad);
  const long backward_allocs = b.stop();
  std::printf("allocations in one 600-step backward pass: %ld\n", backward_allocs);
  EXPECT_LT(backward_allocs, 50);
}

}  // namespace
}  // namespace spikeservo::snn
