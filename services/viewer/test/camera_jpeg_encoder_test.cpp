#include "spikeservo/viewer/camera_jpeg_encoder.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <stdexcept>
#include <string>

namespace spikeservo::viewer {
namespace {

// A mid-grey 640 x 480 frame with a black square, the marker, whose corners are given.
cv::Mat frame_with_square(std::array<float, 8>& corners) {
  cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(128));
  cv::rectangle(grey, cv::Rect(400, 200, 120, 120), cv::Scalar(0), cv::FILLED);
  corners = {400, 200, 520, 200, 520, 320, 400, 320};
  return grey;
}

cv::Mat decode(const std::vector<std::uint8_t>& jpeg) { return cv::imdecode(jpeg, cv::IMREAD_COLOR); }

// How red (the outline's colour, BGR) the reddest pixel within 2 px of (x, y) is: red minus the
// larger of blue and green. JPEG's halved chroma spreads a 2 px line over its neighbours.
int redness(const cv::Mat& bgr, int x, int y) {
  int best = -255;
  for (int v = y - 2; v <= y + 2; ++v) {
    for (int u = x - 2; u <= x + 2; ++u) {
      const auto p = bgr.at<cv::Vec3b>(v, u);
      best = std::max(best, static_cast<int>(p[2]) - std::max<int>(p[0], p[1]));
    }
  }
  return best;
}

// The square's frame as the viewer would send it, decoded.
cv::Mat sent(int downsample, bool visible) {
  std::array<float, 8> corners{};
  const cv::Mat grey = frame_with_square(corners);
  CameraJpegEncoder encoder(downsample, 80);
  return decode(encoder.encode(grey, 7, 42, visible, corners));
}

TEST(CameraJpegEncoderTest, DownsampleTwoSendsAQuarterOfThePixelsWithTheOutlineOnTheShrunkCorners) {
  const cv::Mat out = sent(2, true);
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(out.cols, 320);
  EXPECT_EQ(out.rows, 240);
  // The top edge runs from (200, 100) to (260, 100) in sent pixels; the grey far from it is not red.
  EXPECT_GT(redness(out, 230, 100), 60);
  EXPECT_LT(redness(out, 100, 180), 20);
}

TEST(CameraJpegEncoderTest, DownsampleOneSendsTheFrameAsPublished) {
  const cv::Mat out = sent(1, true);
  EXPECT_EQ(out.cols, 640);
  EXPECT_EQ(out.rows, 480);
  EXPECT_GT(redness(out, 460, 200), 60);
}

TEST(CameraJpegEncoderTest, ALostMarkerIsSentWithoutAnOutline) { EXPECT_LT(redness(sent(2, false), 230, 100), 20); }

TEST(CameraJpegEncoderTest, EachCallEncodesItsOwnFrame) {
  std::array<float, 8> corners{};
  const cv::Mat grey = frame_with_square(corners);
  CameraJpegEncoder encoder(2, 80);
  const std::vector<std::uint8_t> first = encoder.encode(grey, 1, 0, true, corners);
  const cv::Mat black(480, 640, CV_8UC1, cv::Scalar(0));
  const auto& second = encoder.encode(black, 1, 1, false, corners);
  EXPECT_NE(first, second);
  EXPECT_LT(cv::mean(decode(second)(cv::Rect(0, 120, 320, 120)))[0], 5.0) << "the black frame, not the last one";
}

TEST(CameraJpegEncoderTest, BadSettingsAndFramesAreRefusedNamingTheProblem) {
  EXPECT_THROW(CameraJpegEncoder(0, 80), std::invalid_argument);
  EXPECT_THROW(CameraJpegEncoder(9, 80), std::invalid_argument);
  EXPECT_THROW(CameraJpegEncoder(2, 0), std::invalid_argument);
  CameraJpegEncoder encoder(4, 80);
  std::array<float, 8> corners{};
  try {
    encoder.encode(cv::Mat(3, 3, CV_8UC1, cv::Scalar(0)), 1, 0, false, corners);
    FAIL() << "a 3 x 3 frame at downsample 4";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("smaller than the downsample 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(encoder.encode(cv::Mat(480, 640, CV_8UC3), 1, 0, false, corners), std::invalid_argument);
  EXPECT_THROW(encoder.encode(cv::Mat(), 1, 0, false, corners), std::invalid_argument);
}

}  // namespace
}  // namespace spikeservo::viewer
