#include "camera_node.hpp"

#include "spikeservo/camera/camera_pipeline.hpp"
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/node_runtime.hpp"
#include "spikeservo/dds/node_status_reporter.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/msgs/adapters.hpp"

#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>
#include <spikeservo/msg/CameraImagePubSubTypes.h>
#include <spikeservo/msg/FeaturesPubSubTypes.h>
#include <spikeservo/msg/StatePubSubTypes.h>

#include <chrono>
#include <fmt/format.h>
#include <map>

namespace spikeservo::camera {
namespace {

namespace wire = spikeservo::msg;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

class CameraNode {
 public:
  CameraNode(dds::NodeRuntime& rt, const WorldConfig& world, const CameraConfig& cfg)
      : shutdown_(*rt.shutdown),
        cfg_(cfg),
        participant_(rt.participant),
        state_reader_(participant_, dds::topics::kState, rt.ns, dds::qos::kLockstep),
        features_writer_(participant_, dds::topics::kFeatures, rt.ns),
        image_writer_(participant_, dds::topics::kCameraImage, rt.ns),
        reporter_(participant_, rt.node),
        pipeline_(world, cfg) {
    for (const dds::EndpointInfo* e : std::initializer_list<const dds::EndpointInfo*>{
             &state_reader_, &features_writer_, &image_writer_}) {
      reporter_.track(*e);
    }
    ws_.attach(state_reader_.data_condition()).attach(shutdown_.guard());
  }

  void run() {
    reporter_.refuse_duplicate();  // one per kind and namespace
    reporter_.set_state(dds::NodeState::Idle);
    while (!shutdown_.requested()) {
      ws_.wait(dds::NodeStatusReporter::kPeriod);
      while (!shutdown_.requested() && state_reader_.take(state_msg_)) handle_state();
      reporter_.publish_if_due();
    }
    reporter_.set_state(dds::NodeState::Stopping);
    reporter_.publish_now();
    spdlog::info("shutting down after {} frames ({} invalid states)", frames_, invalid_);
  }

 private:
  void handle_state() {
    if (state_msg_.terminal()) {
      reporter_.set_state(dds::NodeState::Idle);
      return;
    }
    auto state = msgs::from_msg(state_msg_);
    if (!state) {
      ++invalid_;
      spdlog::warn("ignoring State with invalid enumerations (episode {}, step {})", state_msg_.episode_id(),
                   state_msg_.step());
      return;
    }
    // The pipeline starts an episode over itself (a new id, or State(0) again), seeded from the
    // State's episode context, so a re-run reproduces the first one.
    reporter_.set_state(dds::NodeState::Running);
    const FeatureVector& f = pipeline_.process(*state);
    if (!f.valid) {
      ++invalid_;
      spdlog::warn("State(episode {}, step {}) has a non-finite pose: features flagged invalid", f.episode_id, f.step);
    }
    features_writer_.write(msgs::to_msg(f));
    ++frames_;
    maybe_publish_image(f);
    reporter_.set_progress(f.episode_id, f.step);
    if (frames_ % 100 == 0) {
      const auto& t = pipeline_.timing();
      reporter_.set_detail(fmt::format("frames={} invalid={} last_ms render={:.2f} detect={:.2f} features={:.2f}",
                                       frames_, invalid_, 1e3 * t.render_s, 1e3 * t.detect_s, 1e3 * t.features_s));
    }
  }

  // Off the lockstep path: at most max_rate_hz frames per wall-clock second.
  void maybe_publish_image(const FeatureVector& f) {
    if (cfg_.image.max_rate_hz <= 0.0) return;
    const auto now = Clock::now();
    if (now - last_image_ < std::chrono::duration<double>(1.0 / cfg_.image.max_rate_hz)) return;
    last_image_ = now;
    const int k = cfg_.image.downsample;
    const cv::Mat& frame = pipeline_.frame();
    if (k > 1) {
      cv::resize(frame, small_, cv::Size(frame.cols / k, frame.rows / k), 0, 0, cv::INTER_AREA);
    }
    const cv::Mat& out = k > 1 ? small_ : frame;
    image_msg_.episode_id(f.episode_id);
    image_msg_.step(f.step);
    image_msg_.width(static_cast<std::uint16_t>(out.cols));
    image_msg_.height(static_cast<std::uint16_t>(out.rows));
    image_msg_.row_stride(static_cast<std::uint32_t>(out.cols));
    image_msg_.encoding("mono8");
    image_msg_.downsample(static_cast<std::uint16_t>(k));
    image_msg_.visible(f.visible);
    std::array<float, 8> corners{};
    for (std::size_t i = 0; i < 8; ++i) corners[i] = f.corners_px[i] / static_cast<float>(k);
    image_msg_.corners_px(corners);
    auto& data = image_msg_.data();
    data.resize(static_cast<std::size_t>(out.cols) * static_cast<std::size_t>(out.rows));
    for (int y = 0; y < out.rows; ++y) {
      std::copy_n(out.ptr<std::uint8_t>(y), out.cols, data.data() + static_cast<std::size_t>(y) * out.cols);
    }
    image_writer_.write(image_msg_);
  }

  dds::ShutdownSignal& shutdown_;
  const CameraConfig& cfg_;
  dds::Participant participant_;
  dds::Reader<wire::StatePubSubType> state_reader_;
  dds::Writer<wire::FeaturesPubSubType> features_writer_;
  dds::Writer<wire::CameraImagePubSubType> image_writer_;
  dds::NodeStatusReporter reporter_;
  dds::WaitSet ws_;
  CameraPipeline pipeline_;
  wire::State state_msg_;
  wire::CameraImage image_msg_;
  cv::Mat small_;
  std::uint64_t frames_ = 0;
  std::uint64_t invalid_ = 0;
  Clock::time_point last_image_{};
};

}  // namespace

int run_camera_node(const ServiceOptions& options) {
  const auto world = options.load_world();
  const auto cfg = options.load_config<CameraConfig>();
  if (options.print_config_if_requested(cfg)) return 0;
  dds::NodeRuntime rt = dds::make_node_runtime(options);
  spdlog::info("{}x{} px, {:.0f} deg horizontal field of view, marker {} ({} m) at [{:.2f}, {:.2f}, {:.2f}] m",
               cfg.intrinsics.width_px, cfg.intrinsics.height_px, cfg.intrinsics.hfov_deg, world.marker.id,
               world.marker.side_m, world.marker.center_W.x(), world.marker.center_W.y(), world.marker.center_W.z());
  CameraNode node(rt, world, cfg);
  node.run();
  return 0;
}

}  // namespace spikeservo::camera
