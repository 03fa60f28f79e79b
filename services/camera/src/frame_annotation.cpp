#include "spikeservo/camera/frame_annotation.hpp"

#include <opencv2/imgproc.hpp>

#include <stdexcept>
#include <vector>

namespace spikeservo::camera {

cv::Mat annotate_frame(const cv::Mat& grey, const FrameMarks& marks) {
  if (grey.empty() || grey.type() != CV_8UC1) throw std::invalid_argument("annotate_frame needs a non-empty mono8 frame");
  cv::Mat out;
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  if (marks.visible) {
    std::vector<cv::Point> quad;
    for (int i = 0; i < 4; ++i) quad.emplace_back(cvRound(marks.corners_px[2 * i]), cvRound(marks.corners_px[2 * i + 1]));
    cv::polylines(out, quad, true, cv::Scalar(0, 0, 255), 2, cv::LINE_AA);
    cv::circle(out, quad[0], 4, cv::Scalar(0, 255, 0), -1, cv::LINE_AA);
  }
  cv::drawMarker(out, cv::Point(out.cols / 2, out.rows / 2), cv::Scalar(255, 128, 0), cv::MARKER_CROSS, 16, 1);
  // Scale 0.5 on a full-size frame; smaller, down to 0.3, until the label fits a shrunk one.
  double scale = 0.5;
  int baseline = 0;
  for (int smaller = 1; smaller <= 4 && cv::getTextSize(marks.label, cv::FONT_HERSHEY_SIMPLEX, scale, 1, &baseline).width >
                                              out.cols - 16;
       ++smaller) {
    scale = 0.5 - 0.05 * smaller;
  }
  cv::putText(out, marks.label, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
  return out;
}

}  // namespace spikeservo::camera
