#include "spikeservo/camera/aruco_detector.hpp"

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>

namespace spikeservo::camera {

struct ArucoDetector::Impl {
  cv::Ptr<cv::aruco::Dictionary> dictionary;
  cv::Ptr<cv::aruco::DetectorParameters> params;
  cv::Ptr<cv::aruco::DetectorParameters> large_params;  // for a large marker at half resolution
  cv::Mat reduced;
  double downscale_above_px = 0.0;
  int refine_win_px = 2;
  std::vector<int> ids;
  std::vector<std::vector<cv::Point2f>> corners, rejected;
};

ArucoDetector::ArucoDetector(const DetectorConfig& c) : impl_(std::make_unique<Impl>()) {
  impl_->dictionary = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  auto p = cv::aruco::DetectorParameters::create();
  p->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  p->cornerRefinementWinSize = c.corner_refinement_win_px;
  p->perspectiveRemovePixelPerCell = c.perspective_remove_px_per_cell;
  p->perspectiveRemoveIgnoredMarginPerCell = c.perspective_remove_ignored_margin;
  p->adaptiveThreshWinSizeMin = c.adaptive_thresh_win_min_px;
  p->adaptiveThreshWinSizeMax = c.adaptive_thresh_win_max_px;
  p->adaptiveThreshWinSizeStep = c.adaptive_thresh_win_step_px;
  impl_->params = p;
  // A marker of 90+ px at half resolution has cells of 15+ px and full contrast: one threshold
  // window (the largest) finds it; the smaller ones only serve small markers.
  auto large = cv::aruco::DetectorParameters::create();
  *large = *p;
  large->adaptiveThreshWinSizeMin = c.adaptive_thresh_win_max_px;
  large->adaptiveThreshWinSizeMax = c.adaptive_thresh_win_max_px;
  impl_->large_params = large;
  impl_->downscale_above_px = c.downscale_above_px;
  impl_->refine_win_px = c.corner_refinement_win_px;
}

ArucoDetector::~ArucoDetector() = default;

std::optional<MarkerDetection> ArucoDetector::detect_in(const cv::Mat& image, cv::Rect area, int wanted_id, int scale,
                                                        int* others) {
  Impl& s = *impl_;
  const cv::Mat src = image(area);
  if (scale > 1) cv::resize(src, s.reduced, cv::Size(area.width / scale, area.height / scale), 0, 0, cv::INTER_AREA);
  cv::aruco::detectMarkers(scale > 1 ? s.reduced : src, s.dictionary, s.corners, s.ids,
                           scale > 1 ? s.large_params : s.params, s.rejected);
  std::optional<MarkerDetection> found;
  int other = 0;
  for (std::size_t i = 0; i < s.ids.size(); ++i) {
    if (s.ids[i] != wanted_id || found) {
      ++other;
      continue;
    }
    MarkerDetection d;
    d.id = s.ids[i];
    // Reduced-image pixel centres sit at scale * (x + 0.5) - 0.5 in the full image.
    const float k = static_cast<float>(scale), off = 0.5F * k - 0.5F;
    for (std::size_t j = 0; j < 4; ++j) {
      d.corners[j] = s.corners[i][j] * k + cv::Point2f(static_cast<float>(area.x) + off, static_cast<float>(area.y) + off);
    }
    if (scale > 1) {
      // Refine at full resolution: the reduced image only located the marker.
      std::vector<cv::Point2f> pts(d.corners.begin(), d.corners.end());
      const int win = std::max(s.refine_win_px, scale + 1);
      cv::cornerSubPix(image, pts, cv::Size(win, win), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS, 30, 0.01));
      std::copy(pts.begin(), pts.end(), d.corners.begin());
    }
    found = d;
  }
  if (others != nullptr) *others = other;
  return found;
}

std::optional<MarkerDetection> ArucoDetector::detect(const cv::Mat& image, int wanted_id,
                                                     const std::optional<cv::Rect>& roi, double expected_side_px,
                                                     int* others) {
  const cv::Rect full(0, 0, image.cols, image.rows);
  // A marker this large survives halving with cells of 15 px or more: detect it at a quarter of
  // the cost, then refine its corners on the full image.
  const int scale = (impl_->downscale_above_px > 0.0 && expected_side_px > impl_->downscale_above_px) ? 2 : 1;
  // First where the marker was (or the whole frame for a large one), then the whole frame at
  // full resolution: at most two passes, also when the marker is gone.
  cv::Rect area = roi ? (*roi & full) : full;
  if (area.width < 32 * scale || area.height < 32 * scale) area = full;  // room for the threshold windows
  if (scale > 1 || area != full) {
    if (auto d = detect_in(image, area, wanted_id, scale, others)) return d;
  }
  return detect_in(image, full, wanted_id, 1, others);
}

}  // namespace spikeservo::camera
