// SnnInference::step must not allocate (the per-Features hot path). Allocations are counted by
// the malloc interposer of test/support/alloc_counter.hpp.
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"
#include "spikeservo/snn_inference/snn_inference.hpp"

#include "alloc_counter.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <vector>

namespace spikeservo::snn_inference {
namespace {

using Counting = spikeservo::testing::AllocationCounter;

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
