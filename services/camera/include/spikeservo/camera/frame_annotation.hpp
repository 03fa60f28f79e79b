#pragma once
// A camera frame made readable for people: the detected marker's outline (red) and top-left corner
// (green), the image centre (the zero of dx, dy) and a label. Used by `spikeservo snapshot` and by
// the evaluator's report frames; nothing on the lockstep path draws.

#include <opencv2/core.hpp>

#include <array>
#include <string>

namespace spikeservo::camera {

struct FrameMarks {
  bool visible = false;                 // draw the quad only for a detection
  std::array<float, 8> corners_px{};    // u0, v0, ..., u3, v3 in the frame's pixels: TL, TR, BR, BL
  std::string label;
};

// A BGR copy of a mono8 frame with the marks drawn. Throws std::invalid_argument for an empty or
// non-mono8 frame.
cv::Mat annotate_frame(const cv::Mat& grey, const FrameMarks& marks);

}  // namespace spikeservo::camera
