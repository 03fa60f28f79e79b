// What the learner adds per episode on top of the SNN core's training step: checkpointing (the
// training state, the latest weights, fsync'd and renamed) and packing the weights to publish.
#include "spikeservo/common/benchmark_main.hpp"
#include "spikeservo/common/rng.hpp"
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

// Everything the learner does with one finished episode of `steps` control steps (the full
// model): judge it, train on it (forward + BPTT + Adam), publish and checkpoint. Its inverse is
// how many control steps per second one learner can absorb, so how many workers it can feed
// (docs/deployment.md, "Scaling").
void BM_AbsorbEpisode(benchmark::State& state) {
  const auto steps = static_cast<std::uint32_t>(state.range(0));
  const auto dir = temp_dir();
  LearnerConfig cfg = bench_config(dir);
  cfg.episodes = 1000000;
  cfg.curriculum.start_steps = steps;
  cfg.curriculum.end_steps = steps;
  SnnLearner l(cfg, TaskConfig{});
  l.start_fresh();
  (void)l.announce();
  Rng rng(7);
  std::uint32_t id = 1;
  for (auto _ : state) {
    state.PauseTiming();
    const auto a = l.next_assignment();
    Attempt at;
    at.index = a->index;
    at.episode_id = id++;
    at.weights_version = a->weights_version;
    at.recorder = EpisodeRecorder(steps);
    at.recorder.begin(at.episode_id, steps);
    for (std::uint32_t k = 0; k < steps; ++k) {
      FeatureVector f;
      f.episode_id = at.episode_id;
      f.step = k;
      for (std::size_t j = 0; j < f.o.size(); ++j) f.o[j] = static_cast<float>(rng.uniform(kObservationLo[j], kObservationHi[j]));
      f.visible = true;
      at.recorder.add_features(f);
      at.recorder.add_command(VelocityCommand{at.episode_id, k, CommandSource::Expert,
                                              Eigen::Vector3d(0.2 * f.o[1], -0.1, 0.05), 0.0});
    }
    EpisodeStatus s;
    s.episode_id = at.episode_id;
    s.event = EpisodeEvent::Finished;
    s.outcome = EpisodeOutcome::Completed;
    s.steps_completed = steps;
    at.status = s;
    state.ResumeTiming();
    l.attempt_finished(std::move(at));
    benchmark::DoNotOptimize(l.judge_next());
    if (l.publish_due()) benchmark::DoNotOptimize(l.publish().crc32);
    if (l.checkpoint_due()) l.checkpoint();
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_AbsorbEpisode)->Arg(100)->Arg(600)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace spikeservo::learner

SPIKESERVO_BENCHMARK_MAIN()
