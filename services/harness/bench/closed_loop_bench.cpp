// In-process closed loop (physics + expert, no DDS): control steps per second.
#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/harness/in_process_harness.hpp"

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

}  // namespace
}  // namespace spikeservo::harness

SPIKESERVO_BENCHMARK_MAIN()
