#include "spikeservo/camera/pinhole_camera.hpp"

#include <cmath>
#include <numbers>

namespace spikeservo::camera {

PinholeCamera::PinholeCamera(const IntrinsicsConfig& k, const MountConfig& mount)
    : width_(k.width_px),
      height_(k.height_px),
      fx_((k.width_px / 2.0) / std::tan(k.hfov_deg * std::numbers::pi / 360.0)),
      fy_(fx_),
      cx_((k.width_px - 1) / 2.0),
      cy_((k.height_px - 1) / 2.0),
      p_BC_(mount.offset_B) {
  // Columns: the C axes expressed in B, before the tilt.
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d(0, -1, 0);
  R.col(1) = Eigen::Vector3d(0, 0, -1);
  R.col(2) = Eigen::Vector3d(1, 0, 0);
  // Tilting the optical axis down is a positive rotation about +y_B (nose-down sense).
  const double tilt = mount.pitch_down_deg * std::numbers::pi / 180.0;
  R_BC_ = Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()).toRotationMatrix() * R;
}

CameraPose PinholeCamera::pose_from_body(const BodyState& body) const {
  const Eigen::Matrix3d R_WB = body.q_WB.normalized().toRotationMatrix();
  return CameraPose{R_WB * R_BC_, body.p_W + R_WB * p_BC_};
}

std::optional<Eigen::Vector2d> PinholeCamera::project(const CameraPose& pose, const Eigen::Vector3d& p_W) const {
  const Eigen::Vector3d p_C = pose.R_WC.transpose() * (p_W - pose.p_WC);
  if (!(p_C.z() > kNearPlane_m)) return std::nullopt;
  return Eigen::Vector2d(fx_ * p_C.x() / p_C.z() + cx_, fy_ * p_C.y() / p_C.z() + cy_);
}

Eigen::Vector3d PinholeCamera::ray_W(const CameraPose& pose, double u, double v) const {
  return pose.R_WC * Eigen::Vector3d((u - cx_) / fx_, (v - cy_) / fy_, 1.0);
}

namespace {
std::array<Eigen::Vector3d, 4> square_W(const MarkerConfig& m, double side_m) {
  const Eigen::Vector3d n = m.normal_W.normalized();
  const Eigen::Vector3d up = m.up_W.normalized();
  const Eigen::Vector3d right = (-n).cross(up);  // the viewer's right, facing the printed face
  const double h = side_m / 2.0;
  return {m.center_W - right * h + up * h, m.center_W + right * h + up * h, m.center_W + right * h - up * h,
          m.center_W - right * h - up * h};
}
}  // namespace

std::array<Eigen::Vector3d, 4> marker_corners_W(const MarkerConfig& marker) { return square_W(marker, marker.side_m); }
std::array<Eigen::Vector3d, 4> board_corners_W(const MarkerConfig& marker) {
  return square_W(marker, marker.board_side_m());
}

}  // namespace spikeservo::camera
