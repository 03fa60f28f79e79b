#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/common/world_config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace spikeservo {
namespace {

using ::testing::HasSubstr;

TEST(WorldConfigTest, DefaultsMatchTheSeedPaper) {
  const WorldConfig w = config::from_yaml<WorldConfig>(YAML::Node(), "defaults");
  EXPECT_EQ(w.marker.center_W, Eigen::Vector3d(2.2, 0.0, 0.8));
  EXPECT_EQ(w.task.target_W, Eigen::Vector3d(2.0, 0.0, 0.8));
  EXPECT_EQ(w.task.initial_min_W, Eigen::Vector3d(-2.0, -1.0, 0.75));
  EXPECT_EQ(w.task.initial_max_W, Eigen::Vector3d(0.0, 1.0, 0.95));
}

TEST(WorldConfigTest, ShippedWorldFileLoadsAndValidates) {
  EXPECT_NO_THROW(config::load_file<WorldConfig>(config_dir() / "world.yaml"));
}

TEST(WorldConfigTest, TargetOutsideBoundsIsRejected) {
  try {
    config::from_yaml<WorldConfig>(YAML::Load("task: {target_W: [9, 0, 1]}"), "w.yaml");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("task.target_W: must lie inside bounds"));
  }
}

TEST(WorldConfigTest, MarkerUpMustBePerpendicularToItsNormal) {
  EXPECT_THROW(config::from_yaml<WorldConfig>(YAML::Load("marker: {up_W: [-1, 0, 1]}"), "w"), config::ConfigError);
}

TEST(InitialPoseTest, SamplesInsideTheBoxDeterministicallyPerSeed) {
  const TaskConfig task;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const InitialPose a = sample_initial_pose(seed, task);
    const InitialPose b = sample_initial_pose(seed, task);
    EXPECT_EQ(a.p_W, b.p_W);
    EXPECT_TRUE((a.p_W.array() >= task.initial_min_W.array()).all());
    EXPECT_TRUE((a.p_W.array() <= task.initial_max_W.array()).all());
    EXPECT_EQ(a.yaw_rad, 0.0);
  }
  EXPECT_NE(sample_initial_pose(1, task).p_W, sample_initial_pose(2, task).p_W);
}

}  // namespace
}  // namespace spikeservo
