#include "spikeservo/harness/in_process_training.hpp"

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
