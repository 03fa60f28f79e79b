#include "spikeservo/camera/frame_annotation.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace spikeservo::camera {
namespace {

int red_pixels(const cv::Mat& bgr) {
  int n = 0;
  for (int r = 0; r < bgr.rows; ++r) {
    for (int c = 0; c < bgr.cols; ++c) {
      const auto& p = bgr.at<cv::Vec3b>(r, c);
      n += (p[2] > 200 && p[1] < 60 && p[0] < 60) ? 1 : 0;
    }
  }
  return n;
}

TEST(FrameAnnotation, DrawsTheDetectedQuadOnlyWhenTheMarkerIsVisible) {
  const cv::Mat grey(240, 320, CV_8UC1, cv::Scalar(128));
  FrameMarks marks{true, {100, 80, 200, 80, 200, 160, 100, 160}, "step 3"};
  const cv::Mat seen = annotate_frame(grey, marks);
  ASSERT_EQ(seen.type(), CV_8UC3);
  ASSERT_EQ(seen.size(), grey.size());
  EXPECT_GT(red_pixels(seen), 400) << "the outline of a 100 x 80 px quad";
  const auto& on_edge = seen.at<cv::Vec3b>(80, 150);
  EXPECT_GT(on_edge[2], 200);
  EXPECT_EQ(seen.at<cv::Vec3b>(120, 150), cv::Vec3b(128, 128, 128)) << "the inside is the frame";
  marks.visible = false;
  EXPECT_EQ(red_pixels(annotate_frame(grey, marks)), 0);
}

// Label pixels (yellow, BGR 0 255 255, anti-aliased) in columns [c0, c1) of the label's band.
int label_pixels(const cv::Mat& bgr, int c0, int c1) {
  int n = 0;
  for (int r = 4; r < 28; ++r) {
    for (int c = c0; c < c1; ++c) {
      const auto& p = bgr.at<cv::Vec3b>(r, c);
      n += (p[1] > 120 && p[2] > 120 && p[0] < 60) ? 1 : 0;
    }
  }
  return n;
}

TEST(FrameAnnotation, ALongLabelIsShrunkToFitANarrowFrameAndKeptAtFullSizeOnAWideOne) {
  const std::string label = "episode 1073741824 step 1999: marker seen";  // the longest the evaluator writes
  const cv::Mat narrow = annotate_frame(cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), {false, {}, label});
  EXPECT_GT(label_pixels(narrow, 8, 160), 50) << "the label is drawn";
  EXPECT_EQ(label_pixels(narrow, 312, 320), 0) << "and ends before the right edge";
  const cv::Mat wide = annotate_frame(cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), {false, {}, label});
  EXPECT_GT(label_pixels(wide, 320, 400), 20) << "at scale 0.5 it runs past the middle of a 640 px frame";
}

TEST(FrameAnnotation, RejectsAFrameThatIsNotMono8) {
  EXPECT_THROW(annotate_frame(cv::Mat(), {}), std::invalid_argument);
  EXPECT_THROW(annotate_frame(cv::Mat(4, 4, CV_8UC3), {}), std::invalid_argument);
}

}  // namespace
}  // namespace spikeservo::camera
