#include "spikeservo/camera/camera_pipeline.hpp"

#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/rng.hpp"

#include <chrono>

namespace spikeservo::camera {

namespace {
using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

cv::Rect bounding_box(const std::array<cv::Point2f, 4>& c) {
  float x0 = c[0].x, y0 = c[0].y, x1 = c[0].x, y1 = c[0].y;
  for (const auto& p : c) {
    x0 = std::min(x0, p.x);
    y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x);
    y1 = std::max(y1, p.y);
  }
  return cv::Rect(cv::Point(static_cast<int>(std::floor(x0)), static_cast<int>(std::floor(y0))),
                  cv::Point(static_cast<int>(std::ceil(x1)) + 1, static_cast<int>(std::ceil(y1)) + 1));
}

cv::Rect grow(const cv::Rect& r, double fraction, int margin) {
  const int dx = static_cast<int>(r.width * fraction / 2.0) + margin;
  const int dy = static_cast<int>(r.height * fraction / 2.0) + margin;
  return cv::Rect(r.x - dx, r.y - dy, r.width + 2 * dx, r.height + 2 * dy);
}
}  // namespace

CameraPipeline::CameraPipeline(const WorldConfig& world, const CameraConfig& config)
    : world_(world),
      cfg_(config),
      camera_(config.intrinsics, config.mount),
      renderer_(world, config, camera_),
      detector_(config.detector),
      events_(camera_.width(), camera_.height(), config.events),
      extractor_(config, camera_) {}

void CameraPipeline::reset(std::uint64_t episode_seed) {
  renderer_.reset(derive_seed(episode_seed, kSeedStreamCamera));
  events_.reset();
  extractor_.reset();
  detection_.reset();
  track_roi_.reset();
}

const FeatureVector& CameraPipeline::process(const VehicleState& state) {
  const auto t0 = Clock::now();
  if (episode_.begins(state.episode_id, state.step)) reset(state.episode.seed);
  const BodyState& b = state.body;
  if (!b.p_W.allFinite() || !b.q_WB.coeffs().allFinite() || b.q_WB.norm() < 1e-9) {
    features_ = extractor_.invalid(state.episode_id, state.step);
    features_.episode = state.episode;
    detection_.reset();
    track_roi_.reset();
    timing_ = FrameTiming{};
    timing_.total_s = seconds(t0, Clock::now());
    features_.compute_time_s = timing_.total_s;
    return features_;
  }
  const cv::Mat& image = renderer_.render(camera_.pose_from_body(b));
  const auto t1 = Clock::now();
  const double last_side = detection_ ? std::sqrt(std::abs(quad_area(detection_->corners))) : 0.0;
  detection_ = detector_.detect(image, world_.marker.id, cfg_.detector.track_roi ? track_roi_ : std::nullopt, last_side);
  const auto t2 = Clock::now();
  std::optional<Eigen::Vector2d> flow;
  events_last_ = 0;
  if (detection_) {
    const cv::Rect box = bounding_box(detection_->corners);
    track_roi_ = grow(box, cfg_.detector.roi_growth, 8);
    const cv::Rect watched = grow(box, 0.0, cfg_.events.roi_margin_px);
    events_last_ = events_.update(image, state.sim_time_s, watched);
    flow = events_.flow(watched, state.sim_time_s);
  } else {
    track_roi_.reset();
    events_.update(image, state.sim_time_s, cv::Rect());  // nothing watched: references lapse
  }
  features_ = extractor_.compute(state.episode_id, state.step, state.sim_time_s, detection_, flow);
  features_.episode = state.episode;
  const auto t3 = Clock::now();
  timing_ = FrameTiming{seconds(t0, t1), seconds(t1, t2), seconds(t2, t3), seconds(t0, t3)};
  features_.compute_time_s = timing_.total_s;
  return features_;
}

}  // namespace spikeservo::camera
