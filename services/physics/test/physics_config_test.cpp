#include "spikeservo/common/paths.hpp"
#include "spikeservo/physics/physics_config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace spikeservo::physics {
namespace {

using ::testing::HasSubstr;

std::string error_of(const std::string& yaml) {
  try {
    config::from_yaml<PhysicsConfig>(YAML::Load(yaml), "physics.yaml");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(PhysicsConfigTest, ShippedFileIsValidAndUsesTheFirmwareGains) {
  const auto cfg = config::load_file<PhysicsConfig>(config_dir() / "physics.yaml");
  EXPECT_EQ(cfg.mode, PhysicsMode::Lockstep);
  EXPECT_EQ(cfg.physics_steps_per_control(), 40);
  EXPECT_EQ(cfg.controller.vx.kp, 25.0);
  EXPECT_EQ(cfg.controller.roll_rate.kp, 250.0);
}

TEST(PhysicsConfigTest, BadValuesNameTheirKey) {
  EXPECT_THAT(error_of("mode: turbo"), HasSubstr("mode: unrecognised value 'turbo'"));
  EXPECT_THAT(error_of("control_period_s: 0.0405"), HasSubstr("control_period_s: must be a whole number"));
  EXPECT_THAT(error_of("vehicle: {mass_kg: -1}"), HasSubstr("vehicle.mass_kg: must be in"));
  EXPECT_THAT(error_of("controller: {roll_rate: {kp: -3}}"), HasSubstr("controller.roll_rate.kp: must be >= 0"));
  EXPECT_THAT(error_of("controller: {velocity_rate_hz: 300}"), HasSubstr("controller.velocity_rate_hz: must divide"));
  EXPECT_THAT(error_of("lockstep: {command_deadline: 2}"), HasSubstr("unknown key 'lockstep.command_deadline'"));
  EXPECT_THAT(error_of("realtime: {level_after_s: 1, motors_off_after_s: 0.5}"),
              HasSubstr("realtime.motors_off_after_s: must exceed level_after_s"));
}

}  // namespace
}  // namespace spikeservo::physics
