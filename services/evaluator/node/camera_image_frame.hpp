#pragma once
// A CameraImage sample as an annotated picture (the detection drawn, labelled with its episode and
// step): what `spikeservo snapshot` writes and what the evaluator keeps for the report.

#include <spikeservo/msg/CameraImage.h>

#include <opencv2/core.hpp>

#include <array>

namespace spikeservo::evaluator {

// The sample's pixels as a mono8 Mat that views them (valid while `m` is unchanged). Throws
// std::runtime_error for a malformed sample (not mono8, or data not height x row_stride).
cv::Mat camera_image_view(const msg::CameraImage& m);

// The detected marker's corners (u0,v0,...,u3,v3) in the sample's pixels.
std::array<float, 8> camera_image_corners(const msg::CameraImage& m);

// The sample annotated; throws as camera_image_view.
cv::Mat annotated_camera_image(const msg::CameraImage& m);

}  // namespace spikeservo::evaluator
