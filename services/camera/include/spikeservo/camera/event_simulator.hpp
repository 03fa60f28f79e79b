#pragma once
// ESIM-like event simulation between consecutive rendered frames, and the time-surface motion
// vector (docs/features.md).
//
// The simulated sensor has `downsample` times fewer pixels per axis than the rendered frame
// (event cameras are typically coarser than frame cameras; it also keeps the per-frame motion in
// pixels small). Each pixel keeps a reference log intensity. When the new frame's log intensity
// L differs from it by at least the contrast threshold C, the pixel fires n = floor(|dL| / C)
// events of the sign of dL, at times spread linearly over the frame interval (ESIM's per-pixel
// linear model), and the reference moves by n C. The time surface keeps each pixel's latest
// event time; it is read as S = exp(-(t - t_last) / tau).
//
// Motion: the time surface moves with the edges that draw it. The motion vector is the shift
// between the two most recent surfaces, S before and after the latest frame's events, over the
// watched area, found by phase correlation (cv::phaseCorrelate, Hann-windowed, on a
// correlation_px grid) and divided by the frame interval. A gradient-based normal-flow estimate
// was measured first and rejected: with frame-interval timestamps an edge that crosses a pixel
// within one frame leaves a staircase surface whose local gradient no longer encodes the speed
// (docs/features.md). Without enough fresh events, or with a weak correlation peak, there is no
// estimate (the feature then reads 0: nothing moves).

#include "spikeservo/camera/camera_config.hpp"

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <optional>

namespace spikeservo::camera {

class EventSimulator {
 public:
  // `width` x `height` is the rendered frame's size; the sensor is that divided by downsample.
  EventSimulator(int width, int height, const EventConfig& config);

  // Forgets all references and events (episode start).
  void reset();
  // Fires the events between the previous frame and `frame` (at time t_s) inside `roi` (frame
  // pixels). Sensor pixels that were not inside the previous call's roi only take `frame` as
  // their new reference. Returns the number of events.
  std::uint32_t update(const cv::Mat& frame, double t_s, const cv::Rect& roi);
  // Image velocity [frame px/s] of the edges inside `roi` (frame pixels) over the latest frame
  // interval, or nullopt when too few pixels fired or the surfaces do not correlate.
  [[nodiscard]] std::optional<Eigen::Vector2d> flow(const cv::Rect& roi, double t_s);
  // The decayed time surface exp(-(t - t_last) / tau) at a sensor pixel, 0 where none fired.
  [[nodiscard]] double surface(int x, int y, double t_s) const;
  [[nodiscard]] int downsample() const { return k_; }
  // Diagnostics of the last flow() call: fresh pixels, phase-correlation peak response.
  [[nodiscard]] int last_fresh_events() const { return last_fresh_events_; }
  [[nodiscard]] double last_response() const { return last_response_; }

  [[nodiscard]] double last_time_s() const { return last_t_s_; }

 private:
  [[nodiscard]] cv::Rect to_sensor(const cv::Rect& frame_roi) const;

  const EventConfig& cfg_;
  int k_;           // frame pixels per sensor pixel, per axis
  cv::Mat sensor_;  // CV_8UC1 frame reduced to the sensor's resolution (scratch)
  cv::Mat ref_;     // CV_32FC1 reference log intensity
  cv::Mat t_last_;  // CV_32FC1 latest event time [s]; -inf: none
  cv::Mat t_prev_;  // CV_32FC1 t_last as it was before the latest frame
  cv::Mat fresh_, s_now_, s_prev_, s_now64_, s_prev64_, hann_;  // scratch for the motion estimate
  cv::Rect prev_roi_;
  cv::Rect prev_surface_roi_;  // where both surfaces are defined
  int last_fresh_events_ = 0;
  double last_response_ = 0.0;
  double last_t_s_ = 0.0;
  double prev_t_s_ = 0.0;
  bool have_frame_ = false;
  std::array<float, 256> log_lut_{};
};

}  // namespace spikeservo::camera
