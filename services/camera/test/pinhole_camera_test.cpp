#include "spikeservo/camera/pinhole_camera.hpp"

#include <gtest/gtest.h>

#include <numbers>

namespace spikeservo::camera {
namespace {

BodyState at(Eigen::Vector3d p, double yaw = 0.0, double pitch = 0.0) {
  BodyState b;
  b.p_W = p;
  b.q_WB = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY());
  return b;
}

class PinholeCameraTest : public ::testing::Test {
 protected:
  IntrinsicsConfig k_;
  MountConfig mount_{Eigen::Vector3d::Zero(), 0.0};
  PinholeCamera cam_{k_, mount_};
};

TEST_F(PinholeCameraTest, FocalLengthFollowsTheHorizontalFieldOfView) {
  EXPECT_NEAR(cam_.fx(), 320.0, 1e-9);  // 640 px, 90 deg
  EXPECT_EQ(cam_.cx(), 319.5);
  EXPECT_EQ(cam_.cy(), 239.5);
}

TEST_F(PinholeCameraTest, ProjectsAheadLeftAndUpToTheExpectedSides) {
  const CameraPose pose = cam_.pose_from_body(at({0, 0, 1}));
  const auto ahead = cam_.project(pose, {2, 0, 1});
  ASSERT_TRUE(ahead);
  EXPECT_NEAR(ahead->x(), cam_.cx(), 1e-9);
  EXPECT_NEAR(ahead->y(), cam_.cy(), 1e-9);
  EXPECT_LT(cam_.project(pose, {2, 0.5, 1})->x(), cam_.cx()) << "+y (left) appears left";
  EXPECT_LT(cam_.project(pose, {2, 0, 1.5})->y(), cam_.cy()) << "+z (up) appears up";
  EXPECT_NEAR(cam_.project(pose, {2, -2, 1})->x(), cam_.cx() + 320.0, 1e-9) << "45 deg right = the image edge";
  EXPECT_FALSE(cam_.project(pose, {-1, 0, 1})) << "behind the camera";
}

TEST_F(PinholeCameraTest, TheViewFollowsTheAttitude) {
  // Pitching nose down moves what is ahead up in the image.
  const CameraPose level = cam_.pose_from_body(at({0, 0, 1}));
  const CameraPose nose_down = cam_.pose_from_body(at({0, 0, 1}, 0.0, 0.2));
  EXPECT_LT(cam_.project(nose_down, {2, 0, 1})->y(), cam_.project(level, {2, 0, 1})->y());
  // Yawing left moves it right.
  const CameraPose yaw_left = cam_.pose_from_body(at({0, 0, 1}, 0.2));
  EXPECT_GT(cam_.project(yaw_left, {2, 0, 1})->x(), cam_.cx());
}

TEST_F(PinholeCameraTest, MountOffsetAndTiltAreApplied) {
  const MountConfig tilted{{0.05, 0.0, 0.02}, 10.0};
  const PinholeCamera cam(k_, tilted);
  const CameraPose pose = cam.pose_from_body(at({0, 0, 1}));
  EXPECT_TRUE(pose.p_WC.isApprox(Eigen::Vector3d(0.05, 0, 1.02)));
  // Looking 10 deg down: a point straight ahead at camera height appears above the centre.
  EXPECT_LT(cam.project(pose, {2.05, 0, 1.02})->y(), cam.cy());
  const Eigen::Vector3d axis = pose.R_WC.col(2);
  EXPECT_NEAR(std::asin(-axis.z()), 10.0 * std::numbers::pi / 180.0, 1e-12);
}

TEST(MarkerGeometryTest, CornersAreInArucoOrderAsSeenFromTheFront) {
  const MarkerConfig m;  // at [2.2, 0, 0.8], facing -x
  const auto c = marker_corners_W(m);
  // The viewer looks along +x: its left is +y, so the top-left corner has y > 0, z > 0.8.
  EXPECT_TRUE(c[0].isApprox(Eigen::Vector3d(2.2, 0.1, 0.9)));
  EXPECT_TRUE(c[1].isApprox(Eigen::Vector3d(2.2, -0.1, 0.9)));
  EXPECT_TRUE(c[2].isApprox(Eigen::Vector3d(2.2, -0.1, 0.7)));
  EXPECT_TRUE(c[3].isApprox(Eigen::Vector3d(2.2, 0.1, 0.7)));
  EXPECT_NEAR((board_corners_W(m)[0] - board_corners_W(m)[1]).norm(), m.board_side_m(), 1e-12);
}

}  // namespace
}  // namespace spikeservo::camera
