#include "spikeservo/physics/firmware_pid.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace spikeservo::physics {
namespace {

TEST(FirmwarePidTest, ProportionalIntegralAndDerivativeTermsAddUp) {
  FirmwarePid pid(PidGains{2.0, 10.0, 0.5, 0.0, 0.0, 0.0}, 100.0);
  // First update from rest: P = 2 * 1, I = 10 * 0.01, D = 0.5 * (1 - 0) / 0.01.
  EXPECT_DOUBLE_EQ(pid.update(1.0), 2.0 + 0.1 + 50.0);
  // Constant error: D vanishes, I keeps growing.
  EXPECT_DOUBLE_EQ(pid.update(1.0), 2.0 + 0.2);
}

TEST(FirmwarePidTest, IntegralIsClampedToItsLimit) {
  FirmwarePid pid(PidGains{0.0, 1.0, 0.0, 0.3, 0.0, 0.0}, 100.0);
  for (int i = 0; i < 1000; ++i) pid.update(5.0);
  EXPECT_DOUBLE_EQ(pid.integral(), 0.3);
  for (int i = 0; i < 1000; ++i) pid.update(-5.0);
  EXPECT_DOUBLE_EQ(pid.integral(), -0.3);
}

TEST(FirmwarePidTest, OutputIsClampedAndZeroLimitMeansUnlimited) {
  FirmwarePid limited(PidGains{100.0, 0.0, 0.0, 0.0, 22.0, 0.0}, 100.0);
  EXPECT_DOUBLE_EQ(limited.update(1.0), 22.0);
  EXPECT_DOUBLE_EQ(limited.update(-1.0), -22.0);
  FirmwarePid unlimited(PidGains{100.0, 0.0, 0.0, 0.0, 0.0, 0.0}, 100.0);
  EXPECT_DOUBLE_EQ(unlimited.update(1.0), 100.0);
}

TEST(FirmwarePidTest, ResetForgetsIntegralAndPreviousError) {
  FirmwarePid pid(PidGains{0.0, 1.0, 1.0, 0.0, 0.0, 0.0}, 100.0);
  pid.update(3.0);
  pid.reset();
  EXPECT_EQ(pid.integral(), 0.0);
  EXPECT_DOUBLE_EQ(pid.update(0.0), 0.0);  // no derivative kick from the pre-reset error
}

TEST(LowPass2Test, PassesDcAndAttenuatesNyquist) {
  LowPass2 f(500.0, 30.0);
  double y = 0.0;
  for (int i = 0; i < 500; ++i) y = f.apply(1.0);
  EXPECT_NEAR(y, 1.0, 1e-9);
  LowPass2 g(500.0, 30.0);
  double peak = 0.0;
  for (int i = 0; i < 500; ++i) {
    const double out = g.apply(i % 2 == 0 ? 1.0 : -1.0);
    if (i > 100) peak = std::max(peak, std::abs(out));
  }
  EXPECT_LT(peak, 1e-6);
}

TEST(LowPass2Test, ZeroCutoffIsAPassThrough) {
  LowPass2 f(500.0, 0.0);
  EXPECT_FALSE(f.enabled());
  EXPECT_EQ(f.apply(3.25), 3.25);
}

}  // namespace
}  // namespace spikeservo::physics
