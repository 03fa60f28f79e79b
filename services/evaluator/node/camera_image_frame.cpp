#include "camera_image_frame.hpp"

#include "spikeservo/evaluator/eval_recording.hpp"

#include <algorithm>
#include <stdexcept>

namespace spikeservo::evaluator {

cv::Mat camera_image_view(const msg::CameraImage& m) {
  if (m.encoding().to_string() != "mono8" || m.data().size() != static_cast<std::size_t>(m.row_stride()) * m.height() ||
      m.row_stride() < m.width() || m.width() == 0 || m.height() == 0) {
    throw std::runtime_error("camera image is malformed (" + m.encoding().to_string() + ")");
  }
  return {m.height(), m.width(), CV_8UC1, const_cast<std::uint8_t*>(m.data().data()), m.row_stride()};
}

std::array<float, 8> camera_image_corners(const msg::CameraImage& m) {
  std::array<float, 8> corners{};
  std::copy(m.corners_px().begin(), m.corners_px().end(), corners.begin());
  return corners;
}

cv::Mat annotated_camera_image(const msg::CameraImage& m) {
  // The view only borrows the sample's bytes; annotate_frame copies them into its result.
  return annotated_frame(camera_image_view(m), m.episode_id(), m.step(), m.visible(), camera_image_corners(m));
}

}  // namespace spikeservo::evaluator
