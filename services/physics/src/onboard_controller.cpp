#include "spikeservo/physics/onboard_controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace spikeservo::physics {

namespace {
constexpr double kDegPerRad = 180.0 / std::numbers::pi;

double wrap_deg(double a) {
  while (a > 180.0) a -= 360.0;
  while (a < -180.0) a += 360.0;
  return a;
}

std::uint64_t divider(double physics_rate_hz, double loop_rate_hz, const char* name) {
  const double ratio = physics_rate_hz / loop_rate_hz;
  const auto n = static_cast<std::uint64_t>(std::llround(ratio));
  if (n < 1 || std::abs(ratio - static_cast<double>(n)) > 1e-9) {
    throw std::invalid_argument(std::string(name) + " rate must divide the physics rate");
  }
  return n;
}
}  // namespace

void ControllerParams::validate(const config::Checker& at) const {
  at.in_range("velocity_rate_hz", velocity_rate_hz, 1.0, 10000.0);
  at.in_range("attitude_rate_hz", attitude_rate_hz, 1.0, 10000.0);
  for (auto [name, g] : {std::pair{"vx", &vx}, {"vy", &vy}, {"vz", &vz}, {"roll", &roll}, {"pitch", &pitch},
                         {"yaw", &yaw}, {"roll_rate", &roll_rate}, {"pitch_rate", &pitch_rate},
                         {"yaw_rate", &yaw_rate}}) {
    g->validate(at.at(name));
  }
  at.in_range("max_tilt_deg", max_tilt_deg, 1.0, 60.0);
  at.positive("thrust_scale", thrust_scale);
  at.in_range("thrust_base_pwm", thrust_base_pwm, 0.0, kPwmMax);
  at.in_range("thrust_min_pwm", thrust_min_pwm, 0.0, kPwmMax);
}

Eigen::Vector3d euler_rpy(const Eigen::Quaterniond& q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  const double roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  const double pitch = std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0));
  const double yaw = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  return {roll, pitch, yaw};
}

OnboardController::OnboardController(const ControllerParams& params, double physics_rate_hz)
    : p_(params),
      velocity_divider_(divider(physics_rate_hz, params.velocity_rate_hz, "velocity loop")),
      attitude_divider_(divider(physics_rate_hz, params.attitude_rate_hz, "attitude loop")),
      attitude_dt_s_(1.0 / params.attitude_rate_hz),
      vx_(params.vx, params.velocity_rate_hz),
      vy_(params.vy, params.velocity_rate_hz),
      vz_(params.vz, params.velocity_rate_hz),
      roll_(params.roll, params.attitude_rate_hz),
      pitch_(params.pitch, params.attitude_rate_hz),
      yaw_(params.yaw, params.attitude_rate_hz),
      roll_rate_(params.roll_rate, params.attitude_rate_hz),
      pitch_rate_(params.pitch_rate, params.attitude_rate_hz),
      yaw_rate_(params.yaw_rate, params.attitude_rate_hz) {}

void OnboardController::reset_loops() {
  for (FirmwarePid* pid : {&vx_, &vy_, &vz_, &roll_, &pitch_, &yaw_, &roll_rate_, &pitch_rate_, &yaw_rate_}) {
    pid->reset();
  }
}

void OnboardController::reset(double yaw_rad) {
  reset_loops();
  roll_sp_deg_ = pitch_sp_deg_ = 0.0;
  yaw_sp_deg_ = yaw_rad * kDegPerRad;
  thrust_pwm_ = 0.0;
  motors_.fill(0.0);
}

void OnboardController::velocity_loop(const VelocitySetpoint& sp, const BodyState& s, double yaw_rad) {
  const double c = std::cos(yaw_rad), sn = std::sin(yaw_rad);
  // World velocities in the yaw-aligned ("body-yaw") frame, as the firmware does.
  const double v_sp_x = sp.v_W.x() * c + sp.v_W.y() * sn;
  const double v_sp_y = -sp.v_W.x() * sn + sp.v_W.y() * c;
  const double v_x = s.v_W.x() * c + s.v_W.y() * sn;
  const double v_y = -s.v_W.x() * sn + s.v_W.y() * c;
  // Nose down (pitch > 0 in FLU) accelerates +x; left side up (roll > 0) accelerates -y.
  pitch_sp_deg_ = std::clamp(vx_.update(v_sp_x - v_x), -p_.max_tilt_deg, p_.max_tilt_deg);
  roll_sp_deg_ = std::clamp(-vy_.update(v_sp_y - v_y), -p_.max_tilt_deg, p_.max_tilt_deg);
  const double thrust = vz_.update(sp.v_W.z() - s.v_W.z()) * p_.thrust_scale + p_.thrust_base_pwm;
  thrust_pwm_ = std::clamp(std::max(thrust, p_.thrust_min_pwm), 0.0, kPwmMax);
}

void OnboardController::attitude_and_rate_loops(const VelocitySetpoint& sp, const BodyState& s,
                                                const Eigen::Vector3d& rpy_rad) {
  yaw_sp_deg_ = wrap_deg(yaw_sp_deg_ + sp.yaw_rate_radps * kDegPerRad * attitude_dt_s_);
  const Eigen::Vector3d rpy_deg = rpy_rad * kDegPerRad;
  const double roll_rate_sp = roll_.update(roll_sp_deg_ - rpy_deg.x());
  const double pitch_rate_sp = pitch_.update(pitch_sp_deg_ - rpy_deg.y());
  const double yaw_rate_sp = yaw_.update(wrap_deg(yaw_sp_deg_ - rpy_deg.z()));
  const Eigen::Vector3d omega_deg = s.omega_B * kDegPerRad;
  ControlOutput out;
  out.thrust_pwm = thrust_pwm_;
  out.roll = roll_rate_.update(roll_rate_sp - omega_deg.x());
  out.pitch = pitch_rate_.update(pitch_rate_sp - omega_deg.y());
  out.yaw = yaw_rate_.update(yaw_rate_sp - omega_deg.z());
  motors_ = mix_quad_x(out);
}

const std::array<double, 4>& OnboardController::update(std::uint64_t tick, const VelocitySetpoint& sp,
                                                        const BodyState& s) {
  if (sp.motors_off) {
    // The firmware resets every PID while the thrust command is zero.
    reset_loops();
    thrust_pwm_ = 0.0;
    motors_.fill(0.0);
    return motors_;
  }
  const bool velocity_due = tick % velocity_divider_ == 0;
  const bool attitude_due = tick % attitude_divider_ == 0;
  if (!velocity_due && !attitude_due) return motors_;
  const Eigen::Vector3d rpy = euler_rpy(s.q_WB);
  if (velocity_due) velocity_loop(sp, s, rpy.z());
  if (attitude_due) attitude_and_rate_loops(sp, s, rpy);
  return motors_;
}

}  // namespace spikeservo::physics
