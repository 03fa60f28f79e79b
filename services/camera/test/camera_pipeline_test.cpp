#include "spikeservo/camera/camera_pipeline.hpp"
#include "spikeservo/common/initial_pose.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace spikeservo::camera {
namespace {

VehicleState state_at(Eigen::Vector3d p, std::uint32_t step = 0, double roll = 0, double pitch = 0, double yaw = 0,
                      std::uint32_t episode = 1, std::uint64_t seed = 7) {
  VehicleState s;
  s.episode.seed = seed;
  s.episode_id = episode;
  s.step = step;
  s.sim_time_s = 0.04 * step;
  s.body.p_W = p;
  s.body.q_WB = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  return s;
}

class CameraPipelineTest : public ::testing::Test {
 protected:
  // One frame from a fresh episode at pose p.
  FeatureVector look(const VehicleState& s) {
    pipeline_.reset(s.episode.seed);
    return pipeline_.process(s);
  }
  WorldConfig world_;
  CameraConfig cfg_;
  CameraPipeline pipeline_{world_, cfg_};
};

TEST_F(CameraPipelineTest, DetectedCornersMatchTheProjectedCornersWithinOnePixelOverAGridOfPoses) {
  const auto corners_W = marker_corners_W(world_.marker);
  int checked = 0;
  double worst = 0.0;
  for (double x : {-2.0, -1.0, 0.0, 1.0, 1.6, 1.95})
    for (double y : {-0.8, 0.0, 0.6})
      for (double z : {0.7, 0.85, 1.0})
        for (double pitch : {0.0, 0.15}) {
          const VehicleState s = state_at({x, y, z}, 0, 0.05, pitch, 0.0);
          look(s);
          const auto pose = pipeline_.camera().pose_from_body(s.body);
          bool all_in_view = true;
          std::array<Eigen::Vector2d, 4> expected;
          for (int i = 0; i < 4; ++i) {
            const auto p = pipeline_.camera().project(pose, corners_W[static_cast<std::size_t>(i)]);
            all_in_view = all_in_view && p && p->x() > 2 && p->y() > 2 && p->x() < 637 && p->y() < 477;
            if (p) expected[static_cast<std::size_t>(i)] = *p;
          }
          if (!all_in_view) continue;
          ASSERT_TRUE(pipeline_.detection()) << "not detected at " << x << " " << y << " " << z << " pitch " << pitch;
          for (std::size_t i = 0; i < 4; ++i) {
            const auto& d = pipeline_.detection()->corners[i];
            const double err = (Eigen::Vector2d(d.x, d.y) - expected[i]).norm();
            worst = std::max(worst, err);
            EXPECT_LT(err, 1.0) << "corner " << i << " at " << x << " " << y << " " << z << " pitch " << pitch;
          }
          ++checked;
        }
  EXPECT_GT(checked, 70);
  RecordProperty("worst_corner_error_px", std::to_string(worst));
}

TEST_F(CameraPipelineTest, OffsetsPointTheWayTheVehicleShouldMove) {
  const auto left = look(state_at({0.0, 0.5, 0.8}));    // vehicle left of the marker line: move -y
  const auto right = look(state_at({0.0, -0.5, 0.8}));  // right of it: move +y
  const auto high = look(state_at({0.0, 0.0, 1.2}));    // above: the marker appears below centre
  const auto low = look(state_at({0.0, 0.0, 0.4}));
  for (const auto& f : {left, right, high, low}) ASSERT_TRUE(f.visible);
  EXPECT_LT(left.o[1], -0.05);
  EXPECT_GT(right.o[1], 0.05);
  EXPECT_GT(high.o[2], 0.05);
  EXPECT_LT(low.o[2], -0.05);
  EXPECT_NEAR(left.o[1], -right.o[1], 0.02) << "symmetric about the marker line";
  const auto centred = look(state_at({0.0, 0.0, 0.8 - cfg_.mount.offset_B.z()}));
  EXPECT_NEAR(centred.o[1], 0.0, 0.01);
  EXPECT_NEAR(centred.o[2], 0.0, 0.01);
}

TEST_F(CameraPipelineTest, ScaleShrinksMonotonicallyWithDistance) {
  double previous = 2.0;
  for (double x = 1.95; x > -2.5; x -= 0.25) {
    const auto f = look(state_at({x, 0.0, 0.8}));
    ASSERT_TRUE(f.visible) << x;
    EXPECT_LT(f.o[3], previous) << x;
    EXPECT_GT(f.o[3], 0.0F);
    EXPECT_LE(f.o[3], 1.0F);
    previous = f.o[3];
  }
}

// Flies the camera along a straight line at constant velocity and returns the features of the
// last frame.
FeatureVector fly(CameraPipeline& p, Eigen::Vector3d start, Eigen::Vector3d v_W, int frames = 8) {
  FeatureVector f;
  for (int k = 0; k < frames; ++k) f = p.process(state_at(start + v_W * 0.04 * k, static_cast<std::uint32_t>(k)));
  return f;
}

TEST_F(CameraPipelineTest, MotionVectorHasTheDocumentedSignAndVanishesWhenStill) {
  const Eigen::Vector3d start(0.5, 0.0, 0.8);
  const auto to_left = fly(pipeline_, start, {0, 0.3, 0});  // marker slides right: dx falls, gx < 0
  const auto to_right = fly(pipeline_, start, {0, -0.3, 0});
  const auto up = fly(pipeline_, start, {0, 0, 0.25});  // marker slides down: dy grows, gy > 0
  const auto down = fly(pipeline_, start, {0, 0, -0.25});
  const auto still = fly(pipeline_, start, {0, 0, 0});
  EXPECT_LT(to_left.o[4], -0.05);
  EXPECT_GT(to_right.o[4], 0.05);
  EXPECT_GT(up.o[5], 0.05);
  EXPECT_LT(down.o[5], -0.05);
  EXPECT_LT(std::abs(to_left.o[5]), std::abs(to_left.o[4])) << "sideways motion is mostly horizontal";
  EXPECT_LT(std::abs(still.o[4]), 0.02);
  EXPECT_LT(std::abs(still.o[5]), 0.02);
}

TEST_F(CameraPipelineTest, TheMarkerIsSeenAtStepZeroFromAtLeast99PercentOfThePaperPosesAndAtTheTarget) {
  int seen = 0;
  constexpr int kPoses = 1000;
  for (int seed = 0; seed < kPoses; ++seed) {
    const InitialPose pose = sample_initial_pose(static_cast<std::uint64_t>(seed), world_.task);
    seen += look(state_at(pose.p_W)).visible ? 1 : 0;
  }
  EXPECT_GE(seen, 990) << seen << " of " << kPoses;
  RecordProperty("coverage", seen);
  EXPECT_TRUE(look(state_at(world_.task.target_W)).visible) << "at p* the marker must be detected";
}

TEST_F(CameraPipelineTest, LosingTheMarkerHoldsTheLastObservationWhileItDecays) {
  const auto seen = pipeline_.process(state_at({0.0, 0.3, 0.9}, 0));
  ASSERT_TRUE(seen.visible);
  EXPECT_EQ(seen.o[0], kQVisible);
  // Turned away from the board: nothing to see.
  const auto lost1 = pipeline_.process(state_at({0.0, 0.3, 0.9}, 1, 0, 0, 3.1));
  const auto lost5 = pipeline_.process(state_at({0.0, 0.3, 0.9}, 5, 0, 0, 3.1));
  EXPECT_FALSE(lost1.visible);
  EXPECT_EQ(lost1.o[0], kQLost);
  EXPECT_EQ(lost5.frames_since_seen, 2U);
  for (std::size_t i = 1; i < 4; ++i) {
    EXPECT_NEAR(lost1.o[i], seen.o[i] * std::exp(-0.04 / cfg_.features.hold_tau_s), 1e-6);
    EXPECT_NEAR(lost5.o[i], seen.o[i] * std::exp(-0.20 / cfg_.features.hold_tau_s), 1e-6);
  }
}

TEST_F(CameraPipelineTest, NonFinitePoseIsFlaggedInvalidAndNothingBreaks) {
  VehicleState s = state_at({0, 0, 0.8});
  s.body.p_W.x() = std::nan("");
  const auto f = look(s);
  EXPECT_FALSE(f.valid);
  EXPECT_FALSE(f.visible);
  for (float v : f.o) EXPECT_TRUE(std::isfinite(v));
  s.body.p_W.x() = 0.0;
  s.body.q_WB = Eigen::Quaterniond(std::nan(""), 0, 0, 0);
  EXPECT_FALSE(pipeline_.process(s).valid);
  // And the next good frame is fine again.
  EXPECT_TRUE(pipeline_.process(state_at({0, 0, 0.8}, 2)).valid);
}

TEST_F(CameraPipelineTest, EveryFeatureStaysFiniteAndInRangeFromWildPoses) {
  Rng rng(5);
  for (std::uint32_t k = 0; k < 300; ++k) {
    const Eigen::Vector3d p(rng.uniform(-3.4, 2.15), rng.uniform(-2.4, 2.4), rng.uniform(0.02, 2.9));
    const auto f = pipeline_.process(state_at(p, k, rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1)));
    EXPECT_TRUE(f.valid);
    EXPECT_TRUE(f.o[0] == kQVisible || f.o[0] == kQLost);
    for (std::size_t i = 1; i < 6; ++i) {
      ASSERT_TRUE(std::isfinite(f.o[i]));
      ASSERT_LE(std::abs(f.o[i]), 1.0F);
    }
    EXPECT_GE(f.o[3], 0.0F);
  }
}

TEST_F(CameraPipelineTest, FramesAndFeaturesAreDeterministicForASeed) {
  auto run = [&](std::uint64_t seed) {
    CameraPipeline p(world_, cfg_);
    std::vector<float> out;
    std::vector<std::uint8_t> last;
    for (std::uint32_t k = 0; k < 10; ++k) {
      const auto f = p.process(state_at({-1.0 + 0.01 * k, 0.2, 0.85}, k, 0.02, 0.05, 0, 1, seed));
      out.insert(out.end(), f.o.begin(), f.o.end());
    }
    last.assign(p.frame().datastart, p.frame().dataend);
    return std::pair{out, last};
  };
  const auto a = run(42), b = run(42), c = run(43);
  EXPECT_EQ(a.first, b.first);
  EXPECT_EQ(a.second, b.second);
  EXPECT_NE(a.second, c.second) << "another seed (from the State's episode context), other noise";
}

TEST_F(CameraPipelineTest, TheViewIsNotTriviallyClean) {
  look(state_at({-1.0, 0.0, 0.8}));
  cv::Scalar mean, stddev;
  const cv::Mat& f = pipeline_.frame();
  cv::meanStdDev(f(cv::Rect(0, 400, 640, 80)), mean, stddev);  // floor, below the board
  EXPECT_GT(stddev[0], 5.0) << "textured floor";
  cv::meanStdDev(f(cv::Rect(0, 0, 100, 100)), mean, stddev);
  EXPECT_GT(mean[0], 60.0);
}

}  // namespace
}  // namespace spikeservo::camera
