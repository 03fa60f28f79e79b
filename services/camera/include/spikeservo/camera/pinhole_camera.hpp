#pragma once
// The onboard pinhole camera. Camera frame C follows OpenCV: z_C along the optical axis (+x_B
// when not tilted), x_C to the image right (-y_B), y_C down (-z_B). Pixel centres are at integer
// (u, v), origin top-left; the principal point is the image centre.

#include "spikeservo/camera/camera_config.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/common/world_config.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <optional>

namespace spikeservo::camera {

struct CameraPose {
  Eigen::Matrix3d R_WC = Eigen::Matrix3d::Identity();  // rotates C vectors into W
  Eigen::Vector3d p_WC = Eigen::Vector3d::Zero();      // optical centre in W [m]
};

class PinholeCamera {
 public:
  static constexpr double kNearPlane_m = 0.01;

  PinholeCamera(const IntrinsicsConfig& intrinsics, const MountConfig& mount);

  [[nodiscard]] CameraPose pose_from_body(const BodyState& body) const;
  // Image position of a world point, or nullopt if it is not in front of the near plane.
  [[nodiscard]] std::optional<Eigen::Vector2d> project(const CameraPose& pose, const Eigen::Vector3d& p_W) const;
  // Unnormalised ray direction in W through pixel (u, v).
  [[nodiscard]] Eigen::Vector3d ray_W(const CameraPose& pose, double u, double v) const;

  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  [[nodiscard]] double fx() const { return fx_; }
  [[nodiscard]] double fy() const { return fy_; }
  [[nodiscard]] double cx() const { return cx_; }
  [[nodiscard]] double cy() const { return cy_; }

 private:
  int width_, height_;
  double fx_, fy_, cx_, cy_;
  Eigen::Matrix3d R_BC_;
  Eigen::Vector3d p_BC_;
};

// Corners of a square on the marker board, as seen by a viewer facing the printed face:
// top-left, top-right, bottom-right, bottom-left (ArUco's corner order).
std::array<Eigen::Vector3d, 4> marker_corners_W(const MarkerConfig& marker);  // the black square
std::array<Eigen::Vector3d, 4> board_corners_W(const MarkerConfig& marker);   // with the quiet zone

}  // namespace spikeservo::camera
