// In-process closed loop (physics + expert, no DDS): control steps per second; and the whole
// in-process training (learner core + N closed loops with the camera, on threads).
#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/harness/in_process_training.hpp"

#include <cstdlib>
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>
#include "spikeservo/common/benchmark_main.hpp"

namespace spikeservo::harness {
namespace {

void BM_InProcessEpisode600(benchmark::State& state) {
  const WorldConfig world;
  const physics::PhysicsConfig physics;
  const expert::ExpertConfig expert;
  InProcessHarness h(world, physics, expert);
  std::uint64_t seed = 0;
  std::int64_t steps = 0;
  for (auto _ : state) {
    const auto rec = h.run(seeded_request(static_cast<std::uint32_t>(seed + 1), seed, 600, world.task), {},
                           /*record=*/false);
    ++seed;
    steps += rec.status.steps_completed;
    benchmark::DoNotOptimize(rec.status.final_p_W);
  }
  state.SetItemsProcessed(steps);
  state.counters["control_steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_InProcessEpisode600)->Unit(benchmark::kMillisecond);

// 20 DAgger (0.5) episodes of 100 steps, camera in the loop, with range(0) worker threads: what
// `spikeservo train --in-process --workers N` sustains, learner included.
void BM_InProcessTraining(benchmark::State& state) {
  const WorldConfig world;
  const ClosedLoopConfigs configs = ClosedLoopConfigs::load(config_dir());
  learner::LearnerConfig cfg;
  cfg.snn.model = configs.inference.model;  // the model the workers' snn_inference runs
  cfg.episodes = 20;
  cfg.workers = static_cast<std::uint32_t>(state.range(0));
  cfg.dagger.beta = 0.5;
  cfg.curriculum.start_steps = cfg.curriculum.end_steps = 100;
  std::string tmpl = "/tmp/spikeservo-training-bench-XXXXXX";
  if (mkdtemp(tmpl.data()) == nullptr) {
    state.SkipWithError("mkdtemp failed");
    return;
  }
  std::int64_t steps = 0, run = 0;
  for (auto _ : state) {
    cfg.run_dir = tmpl + "/" + std::to_string(run++);
    learner::SnnLearner learner(cfg, world.task);
    learner.start_fresh();
    InProcessTraining training(learner, world, configs);
    training.run([] { return false; }, [&](const learner::EpisodeRecord& r) { steps += r.steps_completed; });
  }
  std::filesystem::remove_all(tmpl);
  state.counters["control_steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_InProcessTraining)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

}  // namespace
}  // namespace spikeservo::harness

SPIKESERVO_BENCHMARK_MAIN()
