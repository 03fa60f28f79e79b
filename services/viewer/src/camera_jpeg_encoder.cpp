#include "spikeservo/viewer/camera_jpeg_encoder.hpp"

#include "spikeservo/evaluator/eval_recording.hpp"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <stdexcept>

namespace spikeservo::viewer {

CameraJpegEncoder::CameraJpegEncoder(int downsample, int quality)
    : downsample_(downsample), params_{cv::IMWRITE_JPEG_QUALITY, quality} {
  if (downsample < 1 || downsample > 8) throw std::invalid_argument(fmt::format("image downsample {} is outside [1, 8]", downsample));
  if (quality < 1 || quality > 100) throw std::invalid_argument(fmt::format("JPEG quality {} is outside [1, 100]", quality));
}

const std::vector<std::uint8_t>& CameraJpegEncoder::encode(const cv::Mat& grey, std::uint32_t episode_id,
                                                           std::uint32_t step, bool visible,
                                                           std::array<float, 8> corners_px) {
  if (grey.empty() || grey.type() != CV_8UC1) throw std::invalid_argument("the camera frame is not a non-empty mono8 image");
  if (grey.cols < downsample_ || grey.rows < downsample_) {
    throw std::invalid_argument(
        fmt::format("a {} x {} camera frame is smaller than the downsample {}", grey.cols, grey.rows, downsample_));
  }
  const cv::Mat* frame = &grey;
  if (downsample_ > 1) {
    // INTER_AREA averages each block, as the camera's own image.downsample does.
    cv::resize(grey, small_, cv::Size(grey.cols / downsample_, grey.rows / downsample_), 0, 0, cv::INTER_AREA);
    // Per axis, by the sizes themselves: a side not divisible by the downsample shrinks a little more.
    const float sx = static_cast<float>(small_.cols) / static_cast<float>(grey.cols);
    const float sy = static_cast<float>(small_.rows) / static_cast<float>(grey.rows);
    for (std::size_t i = 0; i < corners_px.size(); i += 2) {
      corners_px[i] *= sx;
      corners_px[i + 1] *= sy;
    }
    frame = &small_;
  }
  const cv::Mat annotated = evaluator::annotated_frame(*frame, episode_id, step, visible, corners_px);
  jpeg_.clear();
  if (!cv::imencode(".jpg", annotated, jpeg_, params_)) throw std::runtime_error("OpenCV could not encode the camera frame as JPEG");
  return jpeg_;
}

}  // namespace spikeservo::viewer
