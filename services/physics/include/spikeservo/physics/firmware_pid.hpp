#pragma once
// The Crazyflie firmware's PID structure (src/modules/src/pid.c): P on error, D on the error's
// difference (optionally low-passed), I clamped to +-integration_limit, and the sum clamped to
// +-output_limit. A limit of 0 means "no limit", as in the firmware.

#include "spikeservo/common/config.hpp"

namespace spikeservo::physics {

// Second-order Butterworth low-pass (the firmware's lpf2p), direct form II.
class LowPass2 {
 public:
  LowPass2() = default;
  LowPass2(double sample_rate_hz, double cutoff_hz);
  double apply(double sample);
  void reset() { d1_ = d2_ = 0.0; }
  [[nodiscard]] bool enabled() const { return enabled_; }

 private:
  bool enabled_ = false;
  double b0_ = 1, b1_ = 0, b2_ = 0, a1_ = 0, a2_ = 0;
  double d1_ = 0, d2_ = 0;
};

struct PidGains {
  double kp = 0.0;
  double ki = 0.0;
  double kd = 0.0;
  double integration_limit = 0.0;  // |integral of error| bound; 0 = unbounded
  double output_limit = 0.0;       // |output| bound; 0 = unbounded
  double d_filter_cutoff_hz = 0.0; // low-pass on the derivative term; 0 = off

  template <class V>
  void visit(V& v) {
    v("kp", kp);
    v("ki", ki);
    v("kd", kd);
    v("integration_limit", integration_limit);
    v("output_limit", output_limit);
    v("d_filter_cutoff_hz", d_filter_cutoff_hz);
  }
  void validate(const config::Checker& at) const;
};

class FirmwarePid {
 public:
  FirmwarePid() = default;
  FirmwarePid(const PidGains& gains, double rate_hz);

  // One update with error = desired - measured. Returns the clamped output.
  double update(double error);
  void reset();
  [[nodiscard]] double integral() const { return integral_; }

 private:
  PidGains g_;
  double dt_s_ = 0.0;
  double prev_error_ = 0.0;
  double integral_ = 0.0;
  LowPass2 d_filter_;
};

}  // namespace spikeservo::physics
