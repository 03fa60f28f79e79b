// The inference service's two costs with the full-size model (64 projection units, 128 LIF
// neurons, T = 8): one SnnInference::step (policy forward pass plus the Command and telemetry it
// fills), and one offer() of a full-size SnnWeights packet (CRC-32, safetensors parse, decode,
// model construction), which runs when weights arrive, off the per-step path.
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"
#include "spikeservo/snn_inference/snn_inference.hpp"

#include <benchmark/benchmark.h>
#include "spikeservo/common/benchmark_main.hpp"

#include <cmath>
#include <stdexcept>

namespace spikeservo::snn_inference {
namespace {

constexpr std::uint32_t kEpisodeSteps = 600;

SnnWeightsUpdate full_packet(std::uint32_t version) {
  const snn::SnnModelConfig m;
  return snn::make_weights_packet(snn::encode_weights(m, snn::SnnParams<float>::pytorch_default(m, 1)), version, 0,
                                  "bench");
}

// A visual-servo-like observation: offsets and scale relaxing toward the target.
FeatureVector servo_features(std::uint32_t step) {
  FeatureVector f;
  f.episode_id = 1;
  f.step = step;
  const float e = std::exp(-static_cast<float>(step) / 90.0F);
  f.o = {1.0F, 0.6F * e, -0.3F * e, 0.6F - 0.45F * e, -0.6F * e / 4.5F, 0.3F * e / 4.5F};
  f.visible = true;
  return f;
}

void BM_InferenceStep(benchmark::State& state) {
  SnnInference inf(SnnInferenceConfig{});
  if (inf.offer(full_packet(1)).outcome != OfferOutcome::Pending) throw std::runtime_error("packet rejected");
  inf.begin_episode(1);
  // Step 0 of the episode is the boundary; the timed steps are 1..599, wrapping without reset.
  (void)inf.step(servo_features(0));
  std::uint32_t k = 1;
  double spikes = 0.0;
  for (auto _ : state) {
    const auto a = inf.step(servo_features(k));
    benchmark::DoNotOptimize(a);
    spikes += a->telemetry.spike_count;
    k = k + 1 == kEpisodeSteps ? 1 : k + 1;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["spikes_per_step"] = spikes / static_cast<double>(state.iterations());
}
BENCHMARK(BM_InferenceStep);

void BM_OfferFullSizePacket(benchmark::State& state) {
  SnnInference inf(SnnInferenceConfig{});
  // Two versions alternate, so neither is ever a duplicate of the pending one.
  const SnnWeightsUpdate packets[2] = {full_packet(1), full_packet(2)};
  int i = 0;
  for (auto _ : state) {
    const OfferResult r = inf.offer(packets[i]);
    if (r.outcome != OfferOutcome::Pending) throw std::runtime_error(r.message);
    benchmark::DoNotOptimize(r);
    i ^= 1;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(packets[0].blob.size()));
  state.counters["blob_bytes"] = static_cast<double>(packets[0].blob.size());
}
BENCHMARK(BM_OfferFullSizePacket)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace spikeservo::snn_inference

SPIKESERVO_BENCHMARK_MAIN()
