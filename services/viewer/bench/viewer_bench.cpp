// The viewer's per-sample cost on the DDS thread: what every State costs when nobody watches
// (the path only), when a client watches (JSON State, transform and scene at their rates), and
// a camera image (annotation excluded: JPEG bytes to base64 JSON).
#include "spikeservo/viewer/viewer_hub.hpp"

#include <benchmark/benchmark.h>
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

}  // namespace
}  // namespace spikeservo::viewer

SPIKESERVO_BENCHMARK_MAIN()
