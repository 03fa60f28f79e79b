// Multi-process tests of the camera service with physics and the expert (real binaries).

#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/test_client.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <signal.h>

#include <cmath>
#include <future>
#include <limits>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using testing::ServiceSet;
using testing::TestClient;

class CameraServiceTest : public ::testing::Test {
 protected:
  CameraServiceTest()
      : world_(config::load_file<WorldConfig>(config_dir() / "world.yaml")),
        physics_(config::load_file<physics::PhysicsConfig>(config_dir() / "physics.yaml")),
        expert_(config::load_file<expert::ExpertConfig>(config_dir() / "expert.yaml")) {}
  WorldConfig world_;
  physics::PhysicsConfig physics_;
  expert::ExpertConfig expert_;
};

TEST_F(CameraServiceTest, FeaturesArriveForEveryStepAndTheExpertFliesBitIdenticallyWithTheCameraRunning) {
  ServiceSet services({"physics", "expert", "camera"});
  ASSERT_TRUE(services.ok()) << services.up_result().out << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.physics_matched(dds::topics::kState, true, 3)) << "expert, camera and the test";
  ASSERT_TRUE(client.node_matched("camera", dds::topics::kFeatures, true, 1));

  constexpr std::uint32_t kSteps = 200, kId = 5150;
  auto cli = std::async(std::launch::async, [&] {
    return services.cli("episode --steps 200 --seed 21 --episode-id 5150");
  });
  std::vector<VehicleState> states;
  while (auto s = client.next_state()) {
    if (s->episode_id != kId) continue;
    states.push_back(*s);
    if (s->terminal) break;
  }
  ASSERT_EQ(cli.get().exit_code, 0);
  // The camera runs behind physics (it is not in the expert's loop); every step still arrives.
  std::vector<FeatureVector> features;
  while (features.size() < kSteps) {
    auto f = client.next_features(20000ms);
    ASSERT_TRUE(f) << "only " << features.size() << " Features arrived";
    if (f->episode_id == kId) features.push_back(*f);
  }
  int visible = 0;
  for (std::uint32_t k = 0; k < kSteps; ++k) {
    const FeatureVector& f = features[k];
    ASSERT_EQ(f.step, k) << "in order, none missing, none twice";
    EXPECT_TRUE(f.valid);
    for (float v : f.o) ASSERT_TRUE(std::isfinite(v));
    EXPECT_GT(f.compute_time_s, 0.0);
    visible += f.visible ? 1 : 0;
  }
  EXPECT_GE(visible, static_cast<int>(0.9 * kSteps));

  // The camera must not disturb the loop: the trajectory equals the camera-free in-process run.
  harness::InProcessHarness h(world_, physics_, expert_);
  const auto ref = h.run(seeded_request(kId, 21, kSteps, world_.task));
  ASSERT_EQ(states.size(), ref.states.size());
  for (std::size_t i = 0; i < states.size(); ++i) testing::expect_bit_identical(states[i], ref.states[i]);
}

TEST_F(CameraServiceTest, SnapshotWritesTheCurrentViewWithTheDetection) {
  ServiceSet services({"physics", "expert", "camera"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  ASSERT_EQ(services.cli("episode --steps 60 --seed 2").exit_code, 0);
  const auto out = services.run_dir() / "view.png";
  const auto r = services.cli("snapshot --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\"visible\":true"));
  const cv::Mat img = cv::imread(out.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 480);
  // The detection is drawn in red: some pixels are strongly red.
  int red = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const auto& p = img.at<cv::Vec3b>(y, x);
      red += (p[2] > 200 && p[1] < 60 && p[0] < 60) ? 1 : 0;
    }
  EXPECT_GT(red, 50);
}

TEST_F(CameraServiceTest, AStateWithANonFinitePoseGivesInvalidFeaturesAndTheCameraCarriesOn) {
  ServiceSet services({"camera"});
  ASSERT_TRUE(services.ok()) << services.up_result().err;
  TestClient client(services.domain());
  ASSERT_TRUE(client.state_writer_matched(1));
  ASSERT_TRUE(client.node_matched("camera", dds::topics::kState, false, 1));
  ASSERT_TRUE(client.node_matched("camera", dds::topics::kFeatures, true, 1));
  VehicleState s;
  s.episode_id = 77;
  s.body.p_W = {0.0, 0.0, 0.8};
  for (std::uint32_t k = 0; k < 6; ++k) {
    s.step = k;
    s.sim_time_s = 0.04 * k;
    s.body.p_W.x() = (k == 2) ? std::numeric_limits<double>::quiet_NaN() : 0.01 * k;
    if (k == 4) s.body.q_WB = Eigen::Quaterniond(std::numeric_limits<double>::infinity(), 0, 0, 0);
    if (k == 5) s.body.q_WB = Eigen::Quaterniond::Identity();
    client.publish_state(s);
  }
  std::vector<FeatureVector> got;
  while (got.size() < 6) {
    auto f = client.next_features(20000ms);
    ASSERT_TRUE(f) << got.size();
    if (f->episode_id == 77) got.push_back(*f);
  }
  for (const auto& f : got) {
    const bool bad = f.step == 2 || f.step == 4;
    EXPECT_EQ(f.valid, !bad) << f.step;
    if (bad) {
      EXPECT_FALSE(f.visible);
      EXPECT_EQ(f.o[0], 0.0F);
    }
    for (float v : f.o) EXPECT_TRUE(std::isfinite(v));
  }
  EXPECT_TRUE(testing::alive(services.pid("camera"))) << "the camera is still running";
  EXPECT_THAT(services.log("camera"), HasSubstr("non-finite pose"));
}

}  // namespace
}  // namespace spikeservo
