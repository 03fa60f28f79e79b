#pragma once
// The camera frame as the viewer sends it (foxglove.CompressedImage): shrunk `downsample` times
// per axis, the detection drawn as `spikeservo snapshot` draws it, JPEG-encoded. Shrinking first
// keeps the encoding, the WebSocket bytes and the browser's decoding small (docs/viewer.md).

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace spikeservo::viewer {

class CameraJpegEncoder {
 public:
  // `downsample` in [1, 8], `quality` in [1, 100] (ViewerConfig checks both); std::invalid_argument otherwise.
  CameraJpegEncoder(int downsample, int quality);

  // `grey`: the frame as the camera published it (mono8), `corners_px` in its pixels. The bytes
  // stay valid until the next call. Throws std::invalid_argument for an empty or non-mono8 frame
  // or one smaller than `downsample` pixels, std::runtime_error when OpenCV cannot encode it.
  const std::vector<std::uint8_t>& encode(const cv::Mat& grey, std::uint32_t episode_id, std::uint32_t step,
                                          bool visible, std::array<float, 8> corners_px);

  [[nodiscard]] int downsample() const { return downsample_; }

 private:
  int downsample_;
  std::vector<int> params_;
  cv::Mat small_;
  std::vector<std::uint8_t> jpeg_;
};

}  // namespace spikeservo::viewer
