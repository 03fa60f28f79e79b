// Per-frame cost of the camera pipeline: render, detect, features (events + motion + o), total,
// at 640x480 and 320x240, at three distances and along an approach trajectory.
#include "spikeservo/camera/camera_pipeline.hpp"
#include "spikeservo/common/process_tuning.hpp"

#include <benchmark/benchmark.h>
#include "spikeservo/common/benchmark_main.hpp"
#include <opencv2/core/utility.hpp>


namespace spikeservo::camera {
namespace {

CameraConfig config_for(int width) {
  CameraConfig c;
  c.intrinsics.width_px = width;
  c.intrinsics.height_px = width * 3 / 4;
  return c;
}

// Hovers with a small sinusoidal sway at `x` m from the origin: the marker moves a little every
// frame, as in flight, so nothing is cached away.
void BM_CameraFrame(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  const double x = static_cast<double>(state.range(1)) / 100.0;
  const WorldConfig world;
  const CameraConfig cfg = config_for(width);
  CameraPipeline p(world, cfg);
  p.reset(1);
  FrameTiming sum;
  std::uint32_t k = 0;
  int visible = 0;
  for (auto _ : state) {
    VehicleState s;
    s.episode_id = 1;
    s.step = k;
    s.sim_time_s = 0.04 * k;
    s.body.p_W = {x, 0.05 * std::sin(0.3 * k), 0.8 + 0.03 * std::cos(0.2 * k)};
    s.body.q_WB = Eigen::AngleAxisd(0.05 * std::sin(0.25 * k), Eigen::Vector3d::UnitY()) * Eigen::Quaterniond::Identity();
    ++k;
    visible += p.process(s).visible ? 1 : 0;
    const FrameTiming& t = p.timing();
    sum.render_s += t.render_s;
    sum.detect_s += t.detect_s;
    sum.features_s += t.features_s;
    sum.total_s += t.total_s;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["render_ms"] = 1e3 * sum.render_s / n;
  state.counters["detect_ms"] = 1e3 * sum.detect_s / n;
  state.counters["features_ms"] = 1e3 * sum.features_s / n;
  state.counters["total_ms"] = 1e3 * sum.total_s / n;
  state.counters["visible"] = visible / n;
}
// Distances from the marker face: x = -2 (4.2 m), 0 (2.2 m), 1.5 (0.7 m), 2.0 (target, 0.2 m).
BENCHMARK(BM_CameraFrame)->ArgsProduct({{640, 320}, {-200, 0, 150, 200}})->ArgNames({"width", "x_cm"})
    ->Unit(benchmark::kMillisecond);

// A whole expert-like approach from x = -2 m to the target in 600 frames: the mean a run pays.
void BM_CameraApproach600(benchmark::State& state) {
  const int width = static_cast<int>(state.range(0));
  const WorldConfig world;
  const CameraConfig cfg = config_for(width);
  CameraPipeline p(world, cfg);
  double total = 0.0;
  std::int64_t frames = 0;
  for (auto _ : state) {
    p.reset(1);
    for (std::uint32_t k = 0; k < 600; ++k) {
      VehicleState s;
      s.episode_id = 1;
      s.step = k;
      s.sim_time_s = 0.04 * k;
      const double a = std::min(1.0, k / 350.0);
      s.body.p_W = {-2.0 + 4.0 * a, 0.6 * (1 - a), 0.9 - 0.1 * a};
      p.process(s);
      total += p.timing().total_s;
      ++frames;
    }
  }
  state.counters["total_ms_per_frame"] = 1e3 * total / static_cast<double>(frames);
}
BENCHMARK(BM_CameraApproach600)->Arg(640)->Arg(320)->ArgName("width")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace spikeservo::camera

SPIKESERVO_BENCHMARK_MAIN()
