#pragma once
// The vehicle's onboard controller, as the Crazyflie firmware runs it in velocity mode
// (controller_pid.c, position_controller_pid.c, attitude_pid_controller.c):
//   1. velocity PID (100 Hz): world velocity error in the yaw-aligned frame -> roll, pitch [deg]
//      and collective thrust [PWM] = 1000 * out + 36000 (min 20000);
//   2. attitude PID (500 Hz): angle error [deg] -> body-rate setpoint [deg/s];
//   3. rate PID (500 Hz): rate error [deg/s] -> roll, pitch, yaw commands (int16 range);
//   4. mixer -> four PWM motor commands.
// Gains and limits are the firmware's cf2 defaults (platform_defaults_cf2.h). Deviations, all
// documented in docs/physics.md: true state instead of the Kalman estimate, FLU signs throughout,
// and velocity/attitude loops aligned to physics ticks.

#include "spikeservo/common/config.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/physics/firmware_pid.hpp"
#include "spikeservo/physics/mixer.hpp"

#include <array>
#include <cstdint>

namespace spikeservo::physics {

struct ControllerParams {
  double velocity_rate_hz = 100.0;  // POSITION_RATE
  double attitude_rate_hz = 500.0;  // ATTITUDE_RATE (attitude and rate loops)

  // Velocity loop: PID_VEL_{X,Y,Z}_K*, output limits pLimit * rpLimitOverhead = 22 deg and
  // UINT16_MAX / 2 / thrustScale = 32.767 (thrust units); integration limit is the firmware's
  // DEFAULT_PID_INTEGRATION_LIMIT (5000).
  PidGains vx{25.0, 1.0, 0.0, 5000.0, 22.0, 0.0};
  PidGains vy{25.0, 1.0, 0.0, 5000.0, 22.0, 0.0};
  PidGains vz{25.0, 15.0, 0.0, 5000.0, 32.767, 0.0};
  double max_tilt_deg = 20.0;        // PID_VEL_ROLL_MAX / PID_VEL_PITCH_MAX
  double thrust_scale = 1000.0;      // PWM per unit of vz-PID output
  double thrust_base_pwm = 36000.0;  // PID_VEL_THRUST_BASE
  double thrust_min_pwm = 20000.0;   // PID_VEL_THRUST_MIN

  // Attitude loop [deg] -> [deg/s].
  PidGains roll{6.0, 3.0, 0.0, 20.0, 0.0, 0.0};
  PidGains pitch{6.0, 3.0, 0.0, 20.0, 0.0, 0.0};
  PidGains yaw{6.0, 1.0, 0.35, 360.0, 0.0, 0.0};

  // Rate loop [deg/s] -> int16 actuator commands; derivative low-pass at 30 Hz
  // (ATTITUDE_ROLL_RATE_LPF_CUTOFF_FREQ / ..._PITCH_...).
  PidGains roll_rate{250.0, 500.0, 2.5, 33.3, 32767.0, 30.0};
  PidGains pitch_rate{250.0, 500.0, 2.5, 33.3, 32767.0, 30.0};
  PidGains yaw_rate{120.0, 16.7, 0.0, 166.7, 32767.0, 0.0};

  template <class V>
  void visit(V& v) {
    v("velocity_rate_hz", velocity_rate_hz);
    v("attitude_rate_hz", attitude_rate_hz);
    v("vx", vx);
    v("vy", vy);
    v("vz", vz);
    v("max_tilt_deg", max_tilt_deg);
    v("thrust_scale", thrust_scale);
    v("thrust_base_pwm", thrust_base_pwm);
    v("thrust_min_pwm", thrust_min_pwm);
    v("roll", roll);
    v("pitch", pitch);
    v("yaw", yaw);
    v("roll_rate", roll_rate);
    v("pitch_rate", pitch_rate);
    v("yaw_rate", yaw_rate);
  }
  void validate(const config::Checker& at) const;
};

struct VelocitySetpoint {
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();  // [m/s]
  double yaw_rate_radps = 0.0;
  bool motors_off = false;  // watchdog stage 2: all motors stop
};

// Roll, pitch, yaw (ZYX, FLU; pitch > 0 = nose down) of q_WB [rad].
Eigen::Vector3d euler_rpy(const Eigen::Quaterniond& q_WB);

class OnboardController {
 public:
  OnboardController(const ControllerParams& params, double physics_rate_hz);

  // Clears every loop's state and aims the yaw setpoint at the current heading.
  void reset(double yaw_rad);
  // Runs the loops due at physics tick `tick` (0-based within the episode) and returns the
  // motor commands, held constant between attitude-loop updates.
  const std::array<double, 4>& update(std::uint64_t tick, const VelocitySetpoint& sp, const BodyState& s);

  [[nodiscard]] const std::array<double, 4>& motor_pwm() const { return motors_; }
  [[nodiscard]] double roll_setpoint_deg() const { return roll_sp_deg_; }
  [[nodiscard]] double pitch_setpoint_deg() const { return pitch_sp_deg_; }
  [[nodiscard]] double thrust_pwm() const { return thrust_pwm_; }

 private:
  void velocity_loop(const VelocitySetpoint& sp, const BodyState& s, double yaw_rad);
  void attitude_and_rate_loops(const VelocitySetpoint& sp, const BodyState& s, const Eigen::Vector3d& rpy_rad);
  void reset_loops();

  const ControllerParams& p_;
  std::uint64_t velocity_divider_ = 10;
  std::uint64_t attitude_divider_ = 2;
  double attitude_dt_s_ = 0.002;
  FirmwarePid vx_, vy_, vz_, roll_, pitch_, yaw_, roll_rate_, pitch_rate_, yaw_rate_;
  double roll_sp_deg_ = 0.0;
  double pitch_sp_deg_ = 0.0;
  double yaw_sp_deg_ = 0.0;
  double thrust_pwm_ = 0.0;
  std::array<double, 4> motors_{};
};

}  // namespace spikeservo::physics
