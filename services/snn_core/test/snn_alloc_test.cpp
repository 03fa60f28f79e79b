// Inference must not allocate per control step. This binary interposes malloc & co. (forwarding to
// glibc's __libc_* entry points) and counts calls while a flag is set; operator new goes through
// malloc, so C++ allocations are counted too.
#include "snn_test_support.hpp"
#include "spikeservo/snn/snn_bptt.hpp"
#include "spikeservo/snn/snn_policy.hpp"
#include "spikeservo/snn/snn_trainer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <memory>
#include <vector>

namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void count() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) noexcept {
  count();
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) noexcept {
  count();
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) noexcept {
  count();
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) noexcept {
  count();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) noexcept {
  count();
  *out = __libc_memalign(a, n);
  return *out != nullptr ? 0 : 12;  // ENOMEM
}
}

namespace spikeservo::snn {
namespace {

struct Counting {
  Counting() {
    g_allocations = 0;
    g_counting = true;
  }
  ~Counting() { g_counting = false; }
  long stop() {
    g_counting = false;
    return g_allocations.load();
  }
};

TEST(SnnAlloc, TheCounterSeesAllocations) {
  Counting c;
  auto v = std::make_unique<std::vector<int>>(100);
  void* p = std::malloc(10);
  std::free(p);
  EXPECT_GE(c.stop(), 3);
}

TEST(SnnAlloc, InferenceStepAndResetNeverAllocate) {
  const SnnModelConfig m;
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
