// Environment steps/s in C++ (the Python module's floor): one ServoEnv, and VectorServoEnv with 2
// and 4 environments, with and without the camera. The Python figures (docs/benchmarks.md) come
// from services/python/bench/env_bench.py in the same run.

#include "spikeservo/common/paths.hpp"
#include "spikeservo/env/vector_servo_env.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

namespace spikeservo::env {
namespace {

void BM_VectorEnvStep(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const bool camera = state.range(1) != 0;
  const EnvSetup s = EnvSetup::load(config_dir(), {}, camera);
  VectorServoEnv v(s, n, n, 1, AutoresetMode::NextStep);
  v.reset();
  std::vector<double> a(3 * n);
  std::uint32_t k = 0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < 3 * n; ++i) a[i] = 0.2 * std::sin(0.01 * k + static_cast<double>(i));
    v.step(a);
    ++k;
  }
  state.counters["env_steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * n), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_VectorEnvStep)
    ->ArgsProduct({{1, 2, 4}, {0, 1}})
    ->ArgNames({"envs", "camera"})
    ->UseRealTime()
    ->MinTime(2.0)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace spikeservo::env

BENCHMARK_MAIN();
