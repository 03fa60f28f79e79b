#pragma once
// The one adapter around OpenCV 4.6's ArUco module (the pre-4.7 contrib API:
// getPredefinedDictionary, DetectorParameters::create, detectMarkers). Nothing else in the
// project includes opencv2/aruco.hpp for detection, so a move to 4.7's ArucoDetector touches
// only this file.

#include "spikeservo/camera/camera_config.hpp"

#include <opencv2/core.hpp>

#include <array>
#include <memory>
#include <optional>
#include <vector>

namespace spikeservo::camera {

struct MarkerDetection {
  int id = -1;
  std::array<cv::Point2f, 4> corners{};  // TL, TR, BR, BL of the marker as printed [px]
};

class ArucoDetector {
 public:
  explicit ArucoDetector(const DetectorConfig& config);
  ~ArucoDetector();
  ArucoDetector(const ArucoDetector&) = delete;
  ArucoDetector& operator=(const ArucoDetector&) = delete;

  // Detects DICT_4X4_50 markers in `image` (CV_8UC1), searching `roi` first when it is given
  // and falling back to the whole image. `expected_side_px` (the last detection's size, 0 if
  // unknown) lets a large marker be found at half resolution and refined at full resolution.
  // Returns the marker with `wanted_id`, if seen; `others` receives how many other markers were seen.
  std::optional<MarkerDetection> detect(const cv::Mat& image, int wanted_id, const std::optional<cv::Rect>& roi,
                                        double expected_side_px = 0.0, int* others = nullptr);

 private:
  std::optional<MarkerDetection> detect_in(const cv::Mat& image, cv::Rect area, int wanted_id, int scale, int* others);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spikeservo::camera
