#include "spikeservo/physics/firmware_pid.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace spikeservo::physics {

LowPass2::LowPass2(double sample_rate_hz, double cutoff_hz) {
  if (cutoff_hz <= 0.0) return;
  enabled_ = true;
  const double ohm = std::tan(std::numbers::pi * cutoff_hz / sample_rate_hz);
  const double c = 1.0 + 2.0 * std::cos(std::numbers::pi / 4.0) * ohm + ohm * ohm;
  b0_ = ohm * ohm / c;
  b1_ = 2.0 * b0_;
  b2_ = b0_;
  a1_ = 2.0 * (ohm * ohm - 1.0) / c;
  a2_ = (1.0 - 2.0 * std::cos(std::numbers::pi / 4.0) * ohm + ohm * ohm) / c;
}

double LowPass2::apply(double sample) {
  if (!enabled_) return sample;
  const double d0 = sample - d1_ * a1_ - d2_ * a2_;
  const double out = d0 * b0_ + d1_ * b1_ + d2_ * b2_;
  d2_ = d1_;
  d1_ = d0;
  return out;
}

void PidGains::validate(const config::Checker& at) const {
  at.non_negative("kp", kp);
  at.non_negative("ki", ki);
  at.non_negative("kd", kd);
  at.non_negative("integration_limit", integration_limit);
  at.non_negative("output_limit", output_limit);
  at.non_negative("d_filter_cutoff_hz", d_filter_cutoff_hz);
}

FirmwarePid::FirmwarePid(const PidGains& gains, double rate_hz)
    : g_(gains), dt_s_(1.0 / rate_hz), d_filter_(rate_hz, gains.d_filter_cutoff_hz) {}

double FirmwarePid::update(double error) {
  double out = g_.kp * error;
  double deriv = (error - prev_error_) / dt_s_;
  deriv = d_filter_.apply(deriv);
  out += g_.kd * deriv;
  integral_ += error * dt_s_;
  if (g_.integration_limit > 0.0) integral_ = std::clamp(integral_, -g_.integration_limit, g_.integration_limit);
  out += g_.ki * integral_;
  if (g_.output_limit > 0.0) out = std::clamp(out, -g_.output_limit, g_.output_limit);
  prev_error_ = error;
  return out;
}

void FirmwarePid::reset() {
  prev_error_ = 0.0;
  integral_ = 0.0;
  d_filter_.reset();
}

}  // namespace spikeservo::physics
