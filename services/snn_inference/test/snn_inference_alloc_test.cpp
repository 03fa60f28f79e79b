// SnnInference::step must not allocate (the per-Features hot path). This binary interposes malloc & co. (forwarding to
// glibc's __libc_* entry points) and counts calls while a flag is set; operator new goes through
// malloc, so C++ allocations are counted too.
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"
#include "spikeservo/snn_inference/snn_inference.hpp"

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

namespace spikeservo::snn_inference {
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

TEST(SnnInferenceAlloc, TheCounterSeesAllocations) {
  Counting c;
  auto v = std::make_unique<std::vector<int>>(100);
  EXPECT_GE(c.stop(), 2);
}

TEST(SnnInferenceAlloc, StepNeverAllocatesNorDoesABoundaryWithoutNewWeights) {
  const snn::SnnModelConfig m;  // the full-size model
  SnnInference inf(SnnInferenceConfig{});
  const auto packet = snn::make_weights_packet(
      snn::encode_weights(m, snn::SnnParams<float>::pytorch_default(m, 1)), 1, 0, "alloc test");
  ASSERT_EQ(inf.offer(packet).outcome, OfferOutcome::Pending);
  inf.begin_episode(1);
  FeatureVector f;
  f.visible = true;
  std::uint32_t spikes = 0;
  Counting c;
  for (std::uint32_t episode = 1; episode <= 3; ++episode) {  // step 0 of episodes 2 and 3 are boundaries
    for (std::uint32_t k = 0; k < 300; ++k) {
      f.episode_id = episode;
      f.step = k;
      f.o = {1.0F, 0.5F - 0.001F * static_cast<float>(k), -0.2F, 0.3F, 0.01F, -0.01F};
      const auto a = inf.step(f);
      if (a) spikes += a->telemetry.spike_count;
    }
  }
  EXPECT_EQ(c.stop(), 0);
  EXPECT_GT(spikes, 0U);
}

}  // namespace
}  // namespace spikeservo::snn_inference
