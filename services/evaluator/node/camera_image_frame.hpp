#pragma once
// A CameraImage sample as an annotated picture (the detection drawn, labelled with its episode and
// step): what `spikeservo snapshot` writes and what the evaluator keeps for the report.

#include <spikeservo/msg/CameraImage.h>

#include <opencv2/core.hpp>

namespace spikeservo::evaluator {

// Throws std::runtime_error for a malformed sample (not mono8, or data not height x row_stride).
cv::Mat annotated_camera_image(const msg::CameraImage& m);

}  // namespace spikeservo::evaluator
