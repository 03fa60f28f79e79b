// What the learner adds per episode on top of the SNN core's training step: checkpointing (the
// training state, the latest weights, fsync'd and renamed) and packing the weights to publish.
#include "spikeservo/common/benchmark_main.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"
#include "spikeservo/snn_learner/snn_learner.hpp"

#include <benchmark/benchmark.h>

#include <filesystem>

namespace spikeservo::learner {
namespace {

LearnerConfig bench_config(const std::filesystem::path& dir) {
  LearnerConfig c;  // the full-size model (64 / 128, T = 8)
  c.run_dir = dir.string();
  return c;
}

std::filesystem::path temp_dir() {
  char tmpl[] = "/tmp/snn-learner-bench-XXXXXX";
  return mkdtemp(tmpl);
}

void BM_Checkpoint(benchmark::State& state) {
  const auto dir = temp_dir();
  SnnLearner l(bench_config(dir), TaskConfig{});
  l.start_fresh();
  for (auto _ : state) l.checkpoint();
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_Checkpoint)->Unit(benchmark::kMillisecond);

void BM_PublishPacket(benchmark::State& state) {
  const auto dir = temp_dir();
  SnnLearner l(bench_config(dir), TaskConfig{});
  l.start_fresh();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const SnnWeightsUpdate p = l.publish();
    bytes = p.blob.size();
    benchmark::DoNotOptimize(p.crc32);
  }
  state.counters["blob_bytes"] = static_cast<double>(bytes);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_PublishPacket)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace spikeservo::learner

SPIKESERVO_BENCHMARK_MAIN()
