// The viewer's per-sample cost on the DDS thread: what every State costs when nobody watches
// (the path only), when a client watches (JSON State, transform and scene at their rates), a
// camera image (JPEG bytes to base64 JSON), and making that JPEG from the camera's frame.
#include "spikeservo/viewer/camera_jpeg_encoder.hpp"
#include "spikeservo/viewer/viewer_hub.hpp"

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>
#include "spikeservo/common/benchmark_main.hpp"

#include <set>

namespace spikeservo::viewer {
namespace {

class CountingSink final : public MessageSink {
 public:
  explicit CountingSink(bool subscribed) : subscribed_(subscribed) {}
  ChannelId add_channel(FoxgloveChannel) override { return ++channels_; }
  [[nodiscard]] bool has_subscribers(ChannelId) const override { return subscribed_; }
  void publish(ChannelId, std::uint64_t, std::string payload) override {
    bytes += payload.size();
    ++messages;
  }
  std::uint64_t bytes = 0, messages = 0;

 private:
  bool subscribed_;
  ChannelId channels_ = 0;
};

ViewerTopicNames names() {
  return {"spikeservo/state", "spikeservo/command", "spikeservo/features", "spikeservo/snn_telemetry",
          "spikeservo/episode_status", "spikeservo/source_switch", "spikeservo/camera_image", "spikeservo/node_status",
          "spikeservo/source_select"};
}

// One State per iteration at 1000 steps per wall-clock second (the lockstep's pace), through the
// hub's rate limits: arg 0 = no subscriber, 1 = every channel subscribed.
void BM_ViewerHubState(benchmark::State& state) {
  CountingSink sink(state.range(0) == 1);
  ViewerHub hub(ViewerConfig{}, WorldConfig{}, names(), sink);
  hub.add_namespace("");
  VehicleState s;
  s.episode_id = 1;
  std::uint64_t now = 1'000'000'000ULL;
  std::uint32_t k = 1;
  for (auto _ : state) {
    s.step = k;
    s.body.p_W = {-2.0 + 0.002 * (k % 2000), 0.1, 0.8};
    hub.on_state("", s, now);
    now += 1'000'000;  // 1 ms
    ++k;
  }
  state.counters["messages_per_state"] = static_cast<double>(sink.messages) / static_cast<double>(state.iterations());
  state.counters["bytes_per_state"] = static_cast<double>(sink.bytes) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_ViewerHubState)->Arg(0)->Arg(1);

// One 40 kB JPEG (the size of a 640 x 480 camera frame at quality 80) as a CompressedImage.
void BM_ViewerHubImage(benchmark::State& state) {
  CountingSink sink(true);
  ViewerHub hub(ViewerConfig{}, WorldConfig{}, names(), sink);
  hub.add_namespace("");
  std::vector<std::uint8_t> jpeg(40000);
  for (std::size_t i = 0; i < jpeg.size(); ++i) jpeg[i] = static_cast<std::uint8_t>(i * 31U);
  std::uint64_t now = 1'000'000'000ULL;
  for (auto _ : state) {
    hub.on_camera_jpeg("", jpeg, now);
    now += 200'000'000;  // always due
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * jpeg.size()));
}
BENCHMARK(BM_ViewerHubImage);

// One camera frame to the JPEG the viewer sends: shrunk by the arg per axis (1 = the camera's
// 640 x 480, 2 = the shipped 320 x 240), annotated, encoded at quality 80. The frame stands in for
// a rendered one: a lit gradient, the marker's dark square with a white inner cell, and the
// renderer's pixel noise (sigma 2 grey levels, deploy/config/camera.yaml).
void BM_CameraJpegEncode(benchmark::State& state) {
  cv::Mat grey(480, 640, CV_8UC1);
  for (int y = 0; y < grey.rows; ++y) {
    for (int x = 0; x < grey.cols; ++x) grey.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(90 + (x + y) / 16);
  }
  cv::rectangle(grey, cv::Rect(260, 180, 120, 120), cv::Scalar(20), cv::FILLED);
  cv::rectangle(grey, cv::Rect(290, 210, 30, 30), cv::Scalar(235), cv::FILLED);
  cv::Mat noise(grey.size(), CV_16SC1);
  cv::RNG rng(1);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 2.0);
  cv::Mat noisy;
  grey.convertTo(noisy, CV_16SC1);
  noisy += noise;
  noisy.convertTo(grey, CV_8UC1);
  const std::array<float, 8> corners{260, 180, 380, 180, 380, 300, 260, 300};
  CameraJpegEncoder encoder(static_cast<int>(state.range(0)), 80);
  std::size_t bytes = 0;
  std::uint32_t step = 0;
  for (auto _ : state) {
    const auto& jpeg = encoder.encode(grey, 1, step++, true, corners);
    bytes = jpeg.size();
    benchmark::DoNotOptimize(jpeg.data());
  }
  state.counters["jpeg_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_CameraJpegEncode)->ArgName("downsample")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace spikeservo::viewer

SPIKESERVO_BENCHMARK_MAIN()
