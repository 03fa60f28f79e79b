#include "spikeservo/camera/event_simulator.hpp"

#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace spikeservo::camera {

namespace {
constexpr float kNoEvent = -std::numeric_limits<float>::infinity();
// DVS pixels respond to log(I + offset): the offset keeps sensor noise on dark pixels from
// firing (a 3-sigma step on the board's black, 20 +- 6 grey levels, stays below C = 0.15).
constexpr float kLogOffset = 20.0F;
constexpr int kMinFreshPixels = 20;        // sensor pixels that fired in the last frame interval
constexpr double kMinFreshFraction = 0.005;  // ... and at least this share of the watched area
}  // namespace

EventSimulator::EventSimulator(int width, int height, const EventConfig& config)
    : cfg_(config), k_(config.downsample) {
  const int w = width / k_, h = height / k_;
  sensor_.create(h, w, CV_8UC1);
  ref_.create(h, w, CV_32FC1);
  t_last_.create(h, w, CV_32FC1);
  t_prev_.create(h, w, CV_32FC1);
  for (int i = 0; i < 256; ++i) log_lut_[static_cast<std::size_t>(i)] = std::log(static_cast<float>(i) + kLogOffset);
  reset();
}

void EventSimulator::reset() {
  t_last_.setTo(kNoEvent);
  t_prev_.setTo(kNoEvent);
  prev_surface_roi_ = cv::Rect();
  prev_roi_ = cv::Rect();
  have_frame_ = false;
  last_t_s_ = 0.0;
}

cv::Rect EventSimulator::to_sensor(const cv::Rect& r) const {
  const cv::Rect s(cv::Point(r.x / k_, r.y / k_), cv::Point((r.x + r.width + k_ - 1) / k_, (r.y + r.height + k_ - 1) / k_));
  return s & cv::Rect(0, 0, ref_.cols, ref_.rows);
}

std::uint32_t EventSimulator::update(const cv::Mat& frame, double t_s, const cv::Rect& frame_roi) {
  const cv::Rect roi = to_sensor(frame_roi);
  if (!roi.empty()) {
    // Each sensor pixel integrates k x k frame pixels (INTER_AREA over the watched area only).
    const cv::Rect src(roi.x * k_, roi.y * k_, roi.width * k_, roi.height * k_);
    cv::resize(frame(src & cv::Rect(0, 0, frame.cols, frame.rows)), sensor_(roi), roi.size(), 0, 0, cv::INTER_AREA);
  }
  // The surface as it was before this frame, for the motion estimate.
  if (!roi.empty()) t_last_(roi).copyTo(t_prev_(roi));
  prev_surface_roi_ = have_frame_ ? (roi & prev_roi_) : cv::Rect();
  const float C = static_cast<float>(cfg_.contrast_threshold);
  const float t0 = static_cast<float>(last_t_s_);
  const float dt = static_cast<float>(t_s - last_t_s_);
  std::uint32_t events = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    const auto* px = sensor_.ptr<std::uint8_t>(y);
    auto* ref = ref_.ptr<float>(y);
    auto* tl = t_last_.ptr<float>(y);
    const bool row_was_in = have_frame_ && y >= prev_roi_.y && y < prev_roi_.y + prev_roi_.height;
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const float L = log_lut_[px[x]];
      if (!row_was_in || x < prev_roi_.x || x >= prev_roi_.x + prev_roi_.width) {
        ref[x] = L;  // new to the watched area: this frame is its reference
        tl[x] = kNoEvent;
        continue;
      }
      const float d = L - ref[x];
      const float mag = std::abs(d);
      if (mag < C) continue;
      const float n = std::floor(mag / C);
      events += static_cast<std::uint32_t>(n);
      // The last of the n events fires when the linearly interpolated log intensity crosses
      // ref + n C, i.e. at fraction n C / |d| of the interval.
      tl[x] = t0 + dt * (n * C / mag);
      ref[x] += std::copysign(n * C, d);
    }
  }
  prev_roi_ = roi;
  prev_t_s_ = last_t_s_;
  last_t_s_ = t_s;
  have_frame_ = true;
  return events;
}

std::optional<Eigen::Vector2d> EventSimulator::flow(const cv::Rect& frame_roi, double t_s) {
  const cv::Rect roi = to_sensor(frame_roi) & prev_surface_roi_;
  const double dt = t_s - prev_t_s_;
  if (roi.width < 8 || roi.height < 8 || !(dt > 0.0)) return std::nullopt;
  // The two most recent time surfaces over the same pixels: S_now from t_last, S_prev from the
  // copy taken before this frame's events.
  // Sample the times on at most a 2n x 2n grid before the exponential (nearest: no blending of
  // "never fired"), then average the surfaces down to n x n.
  const int n = cfg_.correlation_px;
  const cv::Size sampled(std::min(roi.width, 2 * n), std::min(roi.height, 2 * n));
  auto surface_of = [&](const cv::Mat& times, double at, cv::Mat& out) {
    if (sampled == roi.size()) {
      times(roi).copyTo(out);
    } else {
      cv::resize(times(roi), out, sampled, 0, 0, cv::INTER_NEAREST);
    }
    out -= at;  // t_last - t <= 0, -inf where none
    out *= 1.0 / cfg_.tau_s;
    cv::exp(out, out);
  };
  // Without enough fresh events there is no moving edge to measure (sensor noise fires a few).
  cv::compare(t_last_(roi), prev_t_s_, fresh_, cv::CMP_GT);
  const int fresh = cv::countNonZero(fresh_);
  last_fresh_events_ = fresh;
  if (fresh < std::max(kMinFreshPixels, static_cast<int>(kMinFreshFraction * roi.area()))) return std::nullopt;
  surface_of(t_last_, t_s, s_now_);
  surface_of(t_prev_, prev_t_s_, s_prev_);
  // Phase correlation on a fixed-size grid: the surface translates with the edges that drew it.
  cv::resize(s_now_, s_now_, cv::Size(n, n), 0, 0, cv::INTER_AREA);
  cv::resize(s_prev_, s_prev_, cv::Size(n, n), 0, 0, cv::INTER_AREA);
  if (hann_.rows != n) cv::createHanningWindow(hann_, cv::Size(n, n), CV_64F);
  s_now_.convertTo(s_now64_, CV_64F);
  s_prev_.convertTo(s_prev64_, CV_64F);
  double response = 0.0;
  const cv::Point2d shift = cv::phaseCorrelate(s_prev64_, s_now64_, hann_, &response);
  last_response_ = response;
  if (!(response > cfg_.min_correlation)) return std::nullopt;
  const double sx = static_cast<double>(roi.width) / n, sy = static_cast<double>(roi.height) / n;  // grid -> sensor px
  return Eigen::Vector2d(shift.x * sx, shift.y * sy) * (static_cast<double>(k_) / dt);  // [frame px/s]
}

double EventSimulator::surface(int x, int y, double t_s) const {
  const float t = t_last_.at<float>(y, x);
  if (t == kNoEvent) return 0.0;
  return std::exp(-(t_s - t) / cfg_.tau_s);
}

}  // namespace spikeservo::camera
