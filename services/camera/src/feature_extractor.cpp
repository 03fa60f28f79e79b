#include "spikeservo/camera/feature_extractor.hpp"

#include <algorithm>
#include <cmath>

namespace spikeservo::camera {

namespace {
float clip(double v, double lo, double hi) {
  if (!std::isfinite(v)) return 0.0F;
  return static_cast<float>(std::clamp(v, lo, hi));
}
}  // namespace

cv::Point2d quad_centre(const std::array<cv::Point2f, 4>& c) {
  // Diagonals TL-BR and TR-BL: p = a + s (b - a) = c + t (d - c).
  const cv::Point2d a = c[0], b = c[2], p = c[1], q = c[3];
  const cv::Point2d r = b - a, s = q - p;
  const double den = r.x * s.y - r.y * s.x;
  if (std::abs(den) < 1e-12) return (a + b + p + q) * 0.25;
  const double t = ((p.x - a.x) * s.y - (p.y - a.y) * s.x) / den;
  return a + t * r;
}

double quad_area(const std::array<cv::Point2f, 4>& c) {
  double area = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& p = c[i];
    const auto& q = c[(i + 1) % 4];
    area += static_cast<double>(p.x) * q.y - static_cast<double>(q.x) * p.y;
  }
  return area / 2.0;
}

FeatureExtractor::FeatureExtractor(const CameraConfig& config, const PinholeCamera& camera)
    : cfg_(config), camera_(camera) {}

void FeatureExtractor::reset() {
  last_seen_ = {};
  last_seen_t_s_ = 0.0;
  ever_seen_ = false;
  frames_since_seen_ = 0;
}

FeatureVector FeatureExtractor::compute(std::uint32_t episode_id, std::uint32_t step, double t_s,
                                        const std::optional<MarkerDetection>& det,
                                        const std::optional<Eigen::Vector2d>& flow) {
  FeatureVector f;
  f.episode_id = episode_id;
  f.step = step;
  f.valid = true;
  const double half_w = camera_.width() / 2.0, half_h = camera_.height() / 2.0;
  if (det) {
    const cv::Point2d c = quad_centre(det->corners);
    const double area = std::abs(quad_area(det->corners));
    f.o[0] = kQVisible;
    f.o[1] = clip(-(c.x - camera_.cx()) / half_w, -1.0, 1.0);  // inverted: + = marker left of centre = move +y
    f.o[2] = clip((c.y - camera_.cy()) / half_h, -1.0, 1.0);   // + = marker below centre
    f.o[3] = clip(std::sqrt(area) / camera_.width(), 0.0, 1.0);
    const double scale = cfg_.events.flow_scale_px_per_s;
    f.o[4] = flow ? clip(-flow->x() / scale, -1.0, 1.0) : 0.0F;  // same signs as dx, dy
    f.o[5] = flow ? clip(flow->y() / scale, -1.0, 1.0) : 0.0F;
    f.visible = true;
    for (std::size_t i = 0; i < 4; ++i) {
      f.corners_px[2 * i] = det->corners[i].x;
      f.corners_px[2 * i + 1] = det->corners[i].y;
    }
    last_seen_ = f.o;
    last_seen_t_s_ = t_s;
    ever_seen_ = true;
    frames_since_seen_ = 0;
    return f;
  }
  // Lost: hold the last observation while it decays toward 0 (centred, far, still).
  ++frames_since_seen_;
  f.o[0] = kQLost;
  if (ever_seen_) {
    const double decay = std::exp(-std::max(0.0, t_s - last_seen_t_s_) / cfg_.features.hold_tau_s);
    for (std::size_t i = 1; i < 6; ++i) f.o[i] = static_cast<float>(last_seen_[i] * decay);
  }
  f.visible = false;
  f.frames_since_seen = frames_since_seen_;
  return f;
}

FeatureVector FeatureExtractor::invalid(std::uint32_t episode_id, std::uint32_t step) {
  FeatureVector f;
  f.episode_id = episode_id;
  f.step = step;
  f.o[0] = kQLost;
  f.valid = false;
  f.visible = false;
  f.frames_since_seen = ++frames_since_seen_;
  return f;
}

}  // namespace spikeservo::camera
