#include "spikeservo/harness/in_process_training.hpp"

#include "spikeservo/common/initial_pose.hpp"
#include "spikeservo/harness/in_process_harness.hpp"
#include "spikeservo/snn_learner/episode_recorder.hpp"

#include "spikeservo/common/config.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/testing/temp_dir.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace spikeservo::harness {
namespace {

using ::testing::HasSubstr;

struct Trained {
  bool done = false;
  std::vector<nlohmann::json> log;
  std::vector<std::uint8_t> weights;
};

class InProcessTrainingTest : public ::testing::Test {
 protected:
  InProcessTrainingTest() : configs_(ClosedLoopConfigs::load(config_dir())) {}

  learner::LearnerConfig config(const std::filesystem::path& run_dir, std::uint32_t workers) const {
    learner::LearnerConfig c;
    c.snn.model = configs_.inference.model;  // the model the workers' snn_inference runs (deploy/config)
    c.episodes = 8;
    c.workers = workers;
    c.dagger.beta = 0.5;  // the SNN flies, so the pinned weights version decides each episode
    c.curriculum.start_steps = 30;
    c.curriculum.end_steps = 30;
    c.run_dir = run_dir.string();
    return c;
  }

  // Trains (resuming when asked), stopping once `stop_after` episodes were handled in this call.
  Trained train(const std::filesystem::path& run_dir, std::uint32_t workers, bool resume = false,
                std::uint32_t stop_after = 1000) {
    learner::SnnLearner learner(config(run_dir, workers), world_.task);
    if (resume) {
      learner.resume();
    } else {
      learner.start_fresh();
    }
    InProcessTraining training(learner, world_, configs_);
    std::uint32_t handled = 0;
    Trained t;
    t.done = training.run([&] { return handled >= stop_after; }, [&](const learner::EpisodeRecord&) { ++handled; });
    std::ifstream f(run_dir / "train_log.jsonl");
    for (std::string line; std::getline(f, line);) t.log.push_back(nlohmann::json::parse(line));
    t.weights = snn::read_file_bytes(run_dir / "checkpoints" / "latest.safetensors");
    return t;
  }

  static void expect_same(const Trained& a, const Trained& b) {
    ASSERT_EQ(a.log.size(), b.log.size());
    for (std::size_t i = 0; i < a.log.size(); ++i) {
      EXPECT_EQ(a.log[i]["index"], b.log[i]["index"]) << i;
      EXPECT_EQ(a.log[i]["seed"], b.log[i]["seed"]) << i;
      EXPECT_EQ(a.log[i]["weights_version"], b.log[i]["weights_version"]) << i;
      EXPECT_EQ(a.log[i]["loss"], b.log[i]["loss"]) << i;
      EXPECT_EQ(a.log[i]["final_error"], b.log[i]["final_error"]) << i;
    }
    EXPECT_TRUE(a.weights == b.weights) << "the trained weights differ";
  }

  WorldConfig world_;
  ClosedLoopConfigs configs_;
};

// Two worker threads finish in whatever order the scheduler gives them; the results must not care.
TEST_F(InProcessTrainingTest, TwoWorkerThreadsTrainTheSameWeightsEveryTimeAndBothFly) {
  const testing::TempDir a("spikeservo-training"), b("spikeservo-training");
  const Trained first = train(a / "t", 2), second = train(b / "t", 2);
  ASSERT_TRUE(first.done);
  ASSERT_EQ(first.log.size(), 8U);
  expect_same(first, second);
  std::set<std::string> workers;
  for (const auto& l : first.log) {
    EXPECT_TRUE(l["trained"].get<bool>()) << l.dump();
    EXPECT_EQ(l["missed_deadlines"], 0) << "in process nobody answers late";
    workers.insert(l.value("worker", std::string()));
  }
  EXPECT_EQ(workers, (std::set<std::string>{"w1", "w2"}));
  // Version pinning by index: plan i flies what was published after episode i - 2 was handled.
  EXPECT_EQ(first.log[0]["weights_version"], first.log[1]["weights_version"]) << "both fly the announced weights";
  EXPECT_LT(first.log[1]["weights_version"].get<int>(), first.log[3]["weights_version"].get<int>());
}

TEST_F(InProcessTrainingTest, ARunStoppedMidwayAndResumedEqualsAnUninterruptedOne) {
  const testing::TempDir a("spikeservo-training"), b("spikeservo-training");
  const Trained whole = train(a / "t", 2);
  const Trained part = train(b / "t", 2, false, 3);
  EXPECT_FALSE(part.done);
  EXPECT_GE(part.log.size(), 3U);
  EXPECT_LT(part.log.size(), 8U);
  const Trained resumed = train(b / "t", 2, true);
  ASSERT_TRUE(resumed.done);
  expect_same(resumed, whole);
}

// The imitation pair of step k is Features(k) and the expert's Command(k), both made from State(k):
// no one-step offset hides in the lockstep. Fresh cores fed State(0..n-1) in order reproduce both
// bit for bit, the recorder files them under k whatever order they arrive in, and the expert's
// answer to State(k + 1) differs from the label of step k, so an offset would be seen.
TEST_F(InProcessTrainingTest, TheTrainingPairOfStepKIsTheFeaturesAndTheExpertLabelOfStateK) {
  InProcessHarness h(world_, configs_.physics, configs_.expert);
  h.add_camera(configs_.camera);
  EpisodeRequest r;
  r.episode_id = 4;
  r.seed = 77;
  r.pose = sample_initial_pose(77, world_.task);
  r.num_steps = 120;
  r.source = CommandSource::Expert;
  const EpisodeRecord rec = h.run(r);
  ASSERT_EQ(rec.status.outcome, EpisodeOutcome::Completed) << rec.status.reason;
  const std::size_t n = rec.expert.size();
  ASSERT_EQ(n, 120U);
  ASSERT_EQ(rec.features.size(), n);

  expert::PidExpert expert(configs_.expert, world_.task.target_W);
  camera::CameraPipeline camera(world_, configs_.camera);
  learner::EpisodeRecorder recorder(static_cast<std::uint32_t>(n));
  recorder.begin(r.episode_id, static_cast<std::uint32_t>(n));
  for (std::size_t k = n; k-- > 0;) {  // newest first: the recorder files by step, not by arrival
    ASSERT_TRUE(recorder.add_features(rec.features[k]));
    ASSERT_TRUE(recorder.add_command(rec.expert[k]));
  }
  ASSERT_TRUE(recorder.complete(static_cast<std::uint32_t>(n)));
  const auto obs = recorder.observations(static_cast<std::uint32_t>(n));
  const auto labels = recorder.targets(static_cast<std::uint32_t>(n));
  std::size_t label_moved = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const VehicleState& state = rec.states[k];
    ASSERT_EQ(state.step, k);
    const VelocityCommand label = expert.command(state);
    const FeatureVector features = camera.process(state);
    EXPECT_EQ(rec.expert[k].step, k);
    EXPECT_EQ(rec.features[k].step, k);
    EXPECT_EQ(label.v_W, rec.expert[k].v_W) << "step " << k;
    EXPECT_EQ(features.o, rec.features[k].o) << "step " << k;
    const auto col = static_cast<Eigen::Index>(k);
    for (int j = 0; j < 6; ++j) EXPECT_EQ(obs(j, col), features.o[static_cast<std::size_t>(j)]) << k << "," << j;
    EXPECT_EQ(labels.col(col), label.v_W.cast<float>()) << "step " << k;
    if (k + 1 < n) {
      expert::PidExpert ahead = expert;  // what the label would be were it made from State(k + 1)
      if ((ahead.command(rec.states[k + 1]).v_W - label.v_W).norm() > 1e-6) ++label_moved;
    }
  }
  EXPECT_GT(label_moved, n / 2) << "the expert's answers to consecutive States must differ for this check to see an offset";
}

TEST(ClosedLoopConfigsTest, AnOverrideOfAnUnknownServiceOrKeyIsRefusedNamingIt) {
  try {
    (void)ClosedLoopConfigs::load(config_dir(), {{"camera", {"no_such_key=1"}}});
    ADD_FAILURE() << "an unknown key was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no_such_key"));
  }
  try {
    (void)ClosedLoopConfigs::load(config_dir(), {{"learner", {"episodes=1"}}});
    ADD_FAILURE() << "an unknown service was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("'learner' is not a service of a worker set"));
  }
  const auto c = ClosedLoopConfigs::load(config_dir(), {{"physics", {"lockstep.command_deadline_s=0.75"}}});
  EXPECT_EQ(c.physics.lockstep.command_deadline_s, 0.75);
}

}  // namespace
}  // namespace spikeservo::harness
