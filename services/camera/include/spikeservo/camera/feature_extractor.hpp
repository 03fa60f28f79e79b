#pragma once
// Turns a detection and a motion estimate into the SNN's observation o = [q, dx, dy, s, gx, gy]
// (docs/features.md), with the target-loss hold policy. Every output is finite and clipped.

#include "spikeservo/camera/aruco_detector.hpp"
#include "spikeservo/camera/camera_config.hpp"
#include "spikeservo/camera/pinhole_camera.hpp"
#include "spikeservo/common/types.hpp"

#include <Eigen/Core>

#include <optional>

namespace spikeservo::camera {

inline constexpr float kQVisible = 1.0F;  // the expected marker id is detected
inline constexpr float kQLost = 0.0F;     // no marker with the expected id in this frame

// The image position of the marker's centre: the intersection of the quad's diagonals, which a
// perspective view maps the physical centre to (the corners' mean does not).
cv::Point2d quad_centre(const std::array<cv::Point2f, 4>& c);
// Signed area of the quad (shoelace) [px^2].
double quad_area(const std::array<cv::Point2f, 4>& c);

class FeatureExtractor {
 public:
  FeatureExtractor(const CameraConfig& config, const PinholeCamera& camera);

  void reset();
  // Observation for one frame at simulated time t_s. `flow` is the normal flow [px/s].
  FeatureVector compute(std::uint32_t episode_id, std::uint32_t step, double t_s,
                        const std::optional<MarkerDetection>& detection, const std::optional<Eigen::Vector2d>& flow);
  // The observation for a State that cannot be rendered (non-finite pose): flagged invalid.
  FeatureVector invalid(std::uint32_t episode_id, std::uint32_t step);

 private:
  const CameraConfig& cfg_;
  const PinholeCamera& camera_;
  std::array<float, 6> last_seen_{};  // o when the marker was last detected
  double last_seen_t_s_ = 0.0;
  bool ever_seen_ = false;
  std::uint32_t frames_since_seen_ = 0;
};

}  // namespace spikeservo::camera
