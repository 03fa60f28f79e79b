#include "spikeservo/camera/event_simulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace spikeservo::camera {
namespace {

EventConfig full_resolution() {
  EventConfig c;
  c.downsample = 1;
  return c;
}

class EventSimulatorTest : public ::testing::Test {
 protected:
  EventConfig cfg_ = full_resolution();
  EventSimulator sim_{64, 48, cfg_};
  const cv::Rect all_{0, 0, 64, 48};
};

TEST_F(EventSimulatorTest, FirstFrameAndUnchangedFramesFireNothing) {
  cv::Mat f(48, 64, CV_8UC1, cv::Scalar(100));
  EXPECT_EQ(sim_.update(f, 0.0, all_), 0U);
  EXPECT_EQ(sim_.update(f, 0.04, all_), 0U);
  EXPECT_EQ(sim_.surface(10, 10, 0.04), 0.0);
  EXPECT_FALSE(sim_.flow(all_, 0.04));
}

TEST_F(EventSimulatorTest, ABrightnessStepFiresFloorOfLogChangeOverCEventsPerPixelWithinTheInterval) {
  cv::Mat a(48, 64, CV_8UC1, cv::Scalar(80)), b(48, 64, CV_8UC1, cv::Scalar(200));
  sim_.update(a, 1.00, all_);
  const double dlog = std::log(200.0 + 20.0) - std::log(80.0 + 20.0);
  const auto per_pixel = static_cast<std::uint32_t>(std::floor(dlog / cfg_.contrast_threshold));
  EXPECT_EQ(sim_.update(b, 1.04, all_), per_pixel * 64 * 48);
  // The last event fires when the interpolated intensity crosses ref + n C: inside the interval.
  const double s = sim_.surface(5, 5, 1.04);
  EXPECT_GT(s, std::exp(-0.04 / cfg_.tau_s));
  EXPECT_LE(s, 1.0);
  // The reference moved by n C: the same frame again fires nothing.
  EXPECT_EQ(sim_.update(b, 1.08, all_), 0U);
}

TEST_F(EventSimulatorTest, PixelsEnteringTheWatchedAreaOnlyTakeAReference) {
  cv::Mat a(48, 64, CV_8UC1, cv::Scalar(80)), b(48, 64, CV_8UC1, cv::Scalar(200));
  sim_.update(a, 0.0, cv::Rect(0, 0, 32, 48));
  // Only the left half had a reference; the right half just takes one.
  const auto n = sim_.update(b, 0.04, all_);
  const double dlog = std::log(220.0) - std::log(100.0);
  EXPECT_EQ(n, static_cast<std::uint32_t>(std::floor(dlog / cfg_.contrast_threshold)) * 32 * 48);
  EXPECT_EQ(sim_.surface(40, 10, 0.04), 0.0);
  EXPECT_GT(sim_.surface(10, 10, 0.04), 0.0);
}

// An aperiodic pattern of soft-edged dark squares on a bright field (like the marker's cells),
// translating at (vx, vy) px/s for 6 frames; returns the last motion estimate.
Eigen::Vector2d sweep(const EventConfig& cfg, double vx, double vy) {
  EventSimulator sim(240, 240, cfg);
  const cv::Rect area(0, 0, 240, 240);
  const double dt = 0.04;
  // (x, y, side) of each square, in pattern coordinates.
  const std::array<std::array<double, 3>, 7> squares{{{40, 50, 30}, {100, 40, 20}, {160, 70, 36}, {60, 130, 24},
                                                      {130, 140, 40}, {190, 180, 18}, {80, 190, 28}}};
  std::optional<Eigen::Vector2d> f;
  for (int k = 0; k < 6; ++k) {
    cv::Mat img(240, 240, CV_8UC1);
    for (int y = 0; y < 240; ++y) {
      for (int x = 0; x < 240; ++x) {
        const double u = x - vx * dt * k, w = y - vy * dt * k;
        double dark = 0.0;
        for (const auto& q : squares) {
          const double inside = std::min(std::min(u - q[0], q[0] + q[2] - u), std::min(w - q[1], q[1] + q[2] - w));
          dark = std::max(dark, std::clamp(inside / 1.5 + 0.5, 0.0, 1.0));  // 1.5 px soft edge
        }
        img.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(220 - 190 * dark);
      }
    }
    sim.update(img, dt * k, area);
    f = sim.flow(area, dt * k);
  }
  return f ? *f : Eigen::Vector2d(1e9, 1e9);
}

TEST(EventFlowTest, RecoversTheVelocityOfATranslatingPattern) {
  for (const EventConfig& cfg : {full_resolution(), EventConfig{}}) {
    for (const auto& v : {Eigen::Vector2d(150, 0), Eigen::Vector2d(0, -150), Eigen::Vector2d(100, 100),
                          Eigen::Vector2d(-120, 60), Eigen::Vector2d(40, 0)}) {
      const Eigen::Vector2d est = sweep(cfg, v.x(), v.y());
      EXPECT_LT((est - v).norm(), 0.25 * v.norm())
          << "v = " << v.transpose() << " est = " << est.transpose() << " downsample " << cfg.downsample;
    }
  }
}

}  // namespace
}  // namespace spikeservo::camera
