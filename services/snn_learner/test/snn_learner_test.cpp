#include "spikeservo/snn/safetensors.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"
#include "spikeservo/snn_learner/episode_planner.hpp"
#include "spikeservo/snn_learner/episode_recorder.hpp"
#include "spikeservo/snn_learner/progress_line.hpp"
#include "spikeservo/snn_learner/snn_learner.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <vector>

namespace spikeservo::learner {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(Curriculum, RampsLinearlyFromStartToEndSteps) {
  CurriculumConfig c;
  EXPECT_EQ(curriculum_steps(c, 0, 1000), 100U);
  EXPECT_EQ(curriculum_steps(c, 999, 1000), 600U);
  EXPECT_EQ(curriculum_steps(c, 333, 1000), 100U + static_cast<std::uint32_t>(std::lround(333.0 * 500 / 999)));
  for (std::uint32_t i = 1; i < 1000; ++i) EXPECT_GE(curriculum_steps(c, i, 1000), curriculum_steps(c, i - 1, 1000));
  c.ramp_episodes = 11;
  EXPECT_EQ(curriculum_steps(c, 5, 1000), 350U);
  EXPECT_EQ(curriculum_steps(c, 10, 1000), 600U);
  EXPECT_EQ(curriculum_steps(c, 500, 1000), 600U) << "after the ramp: end_steps";
  EXPECT_EQ(curriculum_steps(CurriculumConfig{}, 0, 1), 100U);
}

LearnerConfig small_config(const std::filesystem::path& dir, std::uint32_t episodes = 6) {
  LearnerConfig c;
  c.episodes = episodes;
  c.seed = 11;
  c.curriculum.start_steps = 30;
  c.curriculum.end_steps = 60;
  c.snn.model.proj_hidden = 5;
  c.snn.model.neurons = 7;
  c.snn.training.optimiser.lr = 1e-2;
  c.run_dir = dir.string();
  return c;
}

TEST(EpisodePlanner, PlansAreSeededInsideThePoseBoxAndResumable) {
  const TaskConfig task;
  const LearnerConfig cfg = small_config("/nonexistent", 50);
  EpisodePlanner a(cfg, task), b(cfg, task);
  std::vector<EpisodePlan> plans;
  for (int i = 0; i < 50; ++i) plans.push_back(a.next());
  for (const auto& p : plans) {
    EXPECT_EQ(p.index, &p - plans.data());
    for (int j = 0; j < 3; ++j) {
      EXPECT_GE(p.pose.p_W[j], task.initial_min_W[j]);
      EXPECT_LE(p.pose.p_W[j], task.initial_max_W[j]);
    }
    EXPECT_EQ(p.source, CommandSource::Expert) << "beta 0: the expert flies";
    EXPECT_TRUE(p.schedule.empty());
  }
  EXPECT_EQ(b.next().seed, plans[0].seed);
  EXPECT_NE(plans[0].seed, plans[1].seed);
  // Restored after episode 19, a planner continues exactly.
  EpisodePlanner c(cfg, task);
  for (int i = 0; i < 20; ++i) c.next();
  EpisodePlanner d(cfg, task);
  d.restore(c.next_index(), c.rng_state());
  for (int i = 20; i < 50; ++i) {
    const auto p = d.next();
    EXPECT_EQ(p.index, plans[i].index);
    EXPECT_EQ(p.seed, plans[i].seed);
    EXPECT_EQ(p.pose.p_W, plans[i].pose.p_W);
  }
}

TEST(EpisodePlanner, DaggerHandsEpisodesOrStepsToTheSnnWithProbabilityBetaWithoutChangingThePoses) {
  const TaskConfig task;
  LearnerConfig cfg = small_config("/nonexistent", 400);
  EpisodePlanner expert_only(cfg, task);
  cfg.dagger.beta = 0.3;
  cfg.dagger.start_episode = 100;
  EpisodePlanner per_episode(cfg, task);
  int snn = 0;
  for (std::uint32_t i = 0; i < 400; ++i) {
    const auto e = expert_only.next();
    const auto p = per_episode.next();
    EXPECT_EQ(p.seed, e.seed) << "beta changes who flies, never the poses";
    if (i < 100) {
      EXPECT_EQ(p.source, CommandSource::Expert) << "DAgger starts at start_episode";
    }
    if (p.source == CommandSource::Snn) {
      ++snn;
      EXPECT_EQ(p.snn_steps, p.num_steps);
    }
  }
  EXPECT_NEAR(snn / 300.0, 0.3, 0.08);

  cfg.dagger.mode = DaggerMode::Step;
  cfg.dagger.start_episode = 0;
  EpisodePlanner per_step(cfg, task);
  std::uint64_t steps = 0, snn_steps = 0;
  for (int i = 0; i < 20; ++i) {
    const auto p = per_step.next();
    ASSERT_EQ(p.schedule.size(), p.num_steps);
    EXPECT_EQ(p.source, CommandSource::Expert);
    const auto n = std::count(p.schedule.begin(), p.schedule.end(), CommandSource::Snn);
    EXPECT_EQ(static_cast<std::uint32_t>(n), p.snn_steps);
    steps += p.num_steps;
    snn_steps += p.snn_steps;
    const auto r = p.request(77);
    EXPECT_EQ(r.source_schedule, p.schedule);
    EXPECT_EQ(r.episode_id, 77U);
  }
  EXPECT_NEAR(static_cast<double>(snn_steps) / steps, 0.3, 0.05);
}

VelocityCommand expert_cmd(std::uint32_t id, std::uint32_t k, double v = 0.1) {
  return VelocityCommand{id, k, CommandSource::Expert, Eigen::Vector3d(v, -v, 0.5 * v), 0.0};
}
FeatureVector features(std::uint32_t id, std::uint32_t k, bool visible = true) {
  FeatureVector f;
  f.episode_id = id;
  f.step = k;
  f.o = {1.0F, 0.1F * static_cast<float>(k % 5), -0.2F, 0.05F, 0.0F, 0.0F};
  f.visible = visible;
  f.compute_time_s = 1e-3;
  return f;
}

TEST(EpisodeRecorder, DetectsEveryMissingSampleAndIgnoresForeignOnes) {
  EpisodeRecorder r(8);
  r.begin(5, 10);  // more than the initial capacity: grows once
  for (std::uint32_t k = 0; k < 10; ++k) {
    if (k != 3) {
      EXPECT_TRUE(r.add_features(features(5, k, k % 2 == 0)));
    }
    if (k != 3 && k != 7) {
      EXPECT_TRUE(r.add_command(expert_cmd(5, k)));
    }
  }
  EXPECT_FALSE(r.add_features(features(4, 3))) << "another episode";
  EXPECT_FALSE(r.add_features(features(5, 10))) << "beyond num_steps";
  EXPECT_FALSE(r.add_features(features(5, 2))) << "duplicate";
  VelocityCommand snn = expert_cmd(5, 3);
  snn.source = CommandSource::Snn;
  EXPECT_FALSE(r.add_command(snn)) << "only the expert labels";
  EXPECT_EQ(r.ignored(), 4U);
  EXPECT_EQ(*r.missing(10), "missing Features for 1 step (first: 3), and expert Commands for 2 steps (first: 3)");
  EXPECT_TRUE(r.complete(3)) << "a crash at step 3 needs only steps 0..2";
  EXPECT_THAT(*r.missing(11), HasSubstr("physics reports 11 steps"));
  r.add_features(features(5, 3));
  r.add_command(expert_cmd(5, 3));
  r.add_command(expert_cmd(5, 7));
  EXPECT_TRUE(r.complete(10));
  EXPECT_FLOAT_EQ(r.targets(10)(0, 4), 0.1F);
  EXPECT_FLOAT_EQ(r.observations(10)(1, 4), 0.4F);
  EXPECT_NEAR(r.marker_lost_fraction(10), 0.4, 1e-12);  // odd steps lost, step 3 re-added as visible
  EXPECT_NEAR(r.camera_time_s(10), 10e-3, 1e-12);
  r.begin(6, 4);
  EXPECT_FALSE(r.complete(4)) << "begin() forgets the previous episode";
}

TEST(EpisodeRecorder, NonFiniteOrOutOfRangeSamplesAreIgnoredAndTheGenuineOnesForThatStepStillCount) {
  EpisodeRecorder r(4);
  r.begin(5, 2);
  EXPECT_TRUE(r.add_features(features(5, 1)));
  EXPECT_TRUE(r.add_command(expert_cmd(5, 0)));
  for (const float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), 1e30F, -1.5F}) {
    FeatureVector f = features(5, 0);
    f.o[3] = bad;
    EXPECT_FALSE(r.add_features(f)) << bad;
  }
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::infinity(), 1e300, 101.0}) {
    VelocityCommand c = expert_cmd(5, 1);
    c.v_W.y() = bad;
    EXPECT_FALSE(r.add_command(c)) << bad;
  }
  EXPECT_EQ(r.ignored(), 8U);
  EXPECT_EQ(*r.missing(2), "missing Features for 1 step (first: 0), and expert Commands for 1 step (first: 1)");
  EXPECT_TRUE(r.add_features(features(5, 0)));
  EXPECT_TRUE(r.add_command(expert_cmd(5, 1)));
  EXPECT_TRUE(r.complete(2));
  EXPECT_TRUE(r.observations(2).allFinite());
  EXPECT_TRUE(r.targets(2).allFinite());
}

class SnnLearnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/snn-learner-test-XXXXXX";
    dir_ = mkdtemp(tmpl);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // A deterministic stand-in for a flown episode: the same plan always gives the same samples.
  static EpisodeStatus fly(const EpisodePlan& p, EpisodeRecorder& r, std::uint32_t id, bool drop_one = false) {
    r.begin(id, p.num_steps);
    Rng rng(p.seed);
    for (std::uint32_t k = 0; k < p.num_steps; ++k) {
      FeatureVector f = features(id, k);
      for (std::size_t j = 0; j < f.o.size(); ++j) {  // inside the camera's range, or the recorder drops it
        f.o[j] = static_cast<float>(rng.uniform(kObservationLo[j], kObservationHi[j]));
      }
      if (!(drop_one && k == p.num_steps / 2)) r.add_features(f);
      r.add_command(expert_cmd(id, k, 0.2 * f.o[1]));
    }
    EpisodeStatus s;
    s.episode_id = id;
    s.event = EpisodeEvent::Finished;
    s.outcome = EpisodeOutcome::Completed;
    s.steps_completed = p.num_steps;
    s.final_p_W = {1.9, 0.1, 0.8};
    return s;
  }
  // Runs the learner to the end (or `stop_after` handled episodes), checkpointing as configured.
  static void run(SnnLearner& l, EpisodeRecorder& r, std::uint32_t stop_after = 1000) {
    std::uint32_t id = 1;
    while (!l.done() && l.episodes_handled() < stop_after) {
      const auto st = fly(l.plan(), r, id);
      l.finish_attempt(st, r, id++);
      if (l.publish_due()) (void)l.publish();
      if (l.checkpoint_due()) l.checkpoint();
    }
  }
  static std::vector<std::string> lines(const std::filesystem::path& p) {
    std::ifstream in(p);
    std::vector<std::string> out;
    for (std::string l; std::getline(in, l);) out.push_back(l);
    return out;
  }
  std::filesystem::path dir_;
};

TEST_F(SnnLearnerTest, TrainsEveryCompleteEpisodeAndLogsItsMetrics) {
  SnnLearner l(small_config(dir_), TaskConfig{});
  l.start_fresh();
  EpisodeRecorder r;
  run(l, r);
  EXPECT_TRUE(l.done());
  EXPECT_EQ(l.trainer().episodes(), 6U);
  EXPECT_EQ(l.weights_version(), 6U);
  const auto log = lines(l.log_path());
  ASSERT_EQ(log.size(), 6U);
  const auto j = nlohmann::json::parse(log[2]);
  EXPECT_EQ(j["index"], 2);
  EXPECT_TRUE(j["trained"].get<bool>());
  EXPECT_GT(j["loss"]["total"].get<double>(), 0.0);
  EXPECT_NEAR(j["final_error_m"].get<double>(), std::hypot(0.1, 0.1), 1e-9);
  EXPECT_EQ(j["num_steps"], curriculum_steps(l.config().curriculum, 2, 6));
  EXPECT_TRUE(j.contains("mean_rate"));
  EXPECT_TRUE(std::filesystem::exists(l.checkpoint_dir() / "latest.safetensors"));
  EXPECT_TRUE(std::filesystem::exists(l.checkpoint_dir() / "training_state.safetensors"));
  // The latest weights file and a published packet both hold exactly the trained weights.
  const auto w = snn::load_weights(l.checkpoint_dir() / "latest.safetensors");
  EXPECT_TRUE(w.params == l.trainer().params());
  const SnnWeightsUpdate packet = l.announce();  // re-announces the last published version
  EXPECT_EQ(packet.version, 6U);
  EXPECT_TRUE(snn::unpack_weights_packet(packet, &l.config().snn.model).params == l.trainer().params());
}

TEST_F(SnnLearnerTest, EachEpisodesLogCarriesTheLearningRateOfItsUpdateUnderADecay) {
  LearnerConfig cfg = small_config(dir_);
  auto& opt = cfg.snn.training.optimiser;
  opt.lr = 1e-3;
  opt.lr_decay_start_episode = 2;
  opt.lr_decay_episodes = 2;
  opt.lr_final = 1e-4;
  SnnLearner l(cfg, TaskConfig{});
  l.start_fresh();
  EpisodeRecorder r;
  run(l, r);
  const auto log = lines(l.log_path());
  ASSERT_EQ(log.size(), 6U);
  const std::array<double, 6> expected{1e-3, 1e-3, 1e-3, 0.55e-3, 1e-4, 1e-4};
  for (std::size_t k = 0; k < log.size(); ++k) {
    EXPECT_NEAR(nlohmann::json::parse(log[k])["lr"].get<double>(), expected[k], 1e-15) << "episode " << k;
  }
}

TEST_F(SnnLearnerTest, AnEpisodeWithAMissingSampleIsRetriedThenSkippedNeverTrained) {
  LearnerConfig cfg = small_config(dir_, 2);
  cfg.max_attempts = 2;
  SnnLearner l(cfg, TaskConfig{});
  l.start_fresh();
  EpisodeRecorder r;
  const auto before = l.trainer().params();
  EXPECT_EQ(l.finish_attempt(fly(l.plan(), r, 1, true), r, 1), Verdict::Retry);
  EXPECT_EQ(l.plan().index, 0U) << "the same plan runs again";
  EXPECT_EQ(l.attempt(), 2U);
  EXPECT_EQ(l.finish_attempt(fly(l.plan(), r, 2, true), r, 2), Verdict::Skip);
  EXPECT_TRUE(l.trainer().params() == before) << "nothing was trained";
  (void)l.announce();  // version 1: the initial weights
  EXPECT_FALSE(l.publish_due()) << "a skipped episode changed nothing worth a new version";
  EXPECT_EQ(l.dropped_attempts(), 2U);
  EXPECT_EQ(l.plan().index, 1U);
  // No status at all, then an aborted attempt: both re-run.
  EXPECT_EQ(l.finish_attempt(std::nullopt, r, 3), Verdict::Retry);
  EpisodeStatus aborted = fly(l.plan(), r, 4);
  aborted.outcome = EpisodeOutcome::SourceLost;
  aborted.reason = "no command from snn for 25 consecutive steps";
  EXPECT_EQ(l.finish_attempt(aborted, r, 4), Verdict::Skip);
  l.checkpoint();
  const auto log = lines(l.log_path());
  ASSERT_EQ(log.size(), 4U);
  EXPECT_THAT(log[0], HasSubstr("\"dropped\":\"missing Features for 1 step (first: 15)\""));
  EXPECT_THAT(log[1], HasSubstr("skipped after 2 attempts"));
  EXPECT_THAT(log[2], HasSubstr("\"outcome\":\"lost\""));
  EXPECT_THAT(log[2], Not(HasSubstr("final_error"))) << "no status, no final position";
  EXPECT_THAT(log[3], HasSubstr("source_lost: no command from snn"));
}

TEST_F(SnnLearnerTest, ARejectedRequestStopsTheRunWithPhysicsReason) {
  SnnLearner l(small_config(dir_), TaskConfig{});
  l.start_fresh();
  EpisodeRecorder r;
  EpisodeStatus s = fly(l.plan(), r, 1);
  s.outcome = EpisodeOutcome::Rejected;
  s.reason = "num_steps 600 exceeds max_steps 500";
  try {
    l.finish_attempt(s, r, 1);
    FAIL() << "expected a throw";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("physics rejected episode 1 (index 0): num_steps 600 exceeds max_steps 500"));
  }
}

TEST_F(SnnLearnerTest, AResumedRunEndsWithWeightsIdenticalToAnUninterruptedOne) {
  const auto full_dir = dir_ / "full", cut_dir = dir_ / "cut";
  EpisodeRecorder r;
  SnnLearner full(small_config(full_dir), TaskConfig{});
  full.start_fresh();
  run(full, r);

  {
    SnnLearner first(small_config(cut_dir), TaskConfig{});
    first.start_fresh();
    run(first, r, 3);
    // Killed mid-episode 4: its log line was written but it never reached a checkpoint.
    const auto st = fly(first.plan(), r, 99);
    first.finish_attempt(st, r, 99);
  }
  SnnLearner fresh_again(small_config(cut_dir), TaskConfig{});
  EXPECT_THROW(fresh_again.start_fresh(), std::runtime_error) << "an existing run is never overwritten";

  SnnLearner resumed(small_config(cut_dir), TaskConfig{});
  resumed.resume();
  EXPECT_EQ(resumed.episodes_handled(), 3U);
  EXPECT_EQ(resumed.trainer().episodes(), 3U);
  EXPECT_EQ(resumed.announce().version, 3U) << "re-announces the last published weights";
  run(resumed, r);
  EXPECT_TRUE(resumed.trainer().params() == full.trainer().params());
  EXPECT_TRUE(resumed.trainer().optimiser_state().exp_avg == full.trainer().optimiser_state().exp_avg);
  EXPECT_EQ(resumed.weights_version(), full.weights_version());
  const auto a = lines(full.log_path()), b = lines(resumed.log_path());
  ASSERT_EQ(a.size(), b.size()) << "the interrupted episode's line was cut";
  for (std::size_t i = 0; i < a.size(); ++i) {
    auto ja = nlohmann::json::parse(a[i]), jb = nlohmann::json::parse(b[i]);
    EXPECT_EQ(ja["loss"], jb["loss"]) << i;
  }
}

TEST_F(SnnLearnerTest, ResumeRefusesAMissingCheckpointOrAnotherPlan) {
  SnnLearner none(small_config(dir_), TaskConfig{});
  try {
    none.resume();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("no checkpoint at"));
  }
  SnnLearner l(small_config(dir_), TaskConfig{});
  l.start_fresh();
  EpisodeRecorder r;
  run(l, r, 2);
  LearnerConfig other = small_config(dir_);
  other.seed = 12;
  SnnLearner o(other, TaskConfig{});
  try {
    o.resume();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("another plan"));
    EXPECT_THAT(e.what(), HasSubstr("seed 12"));
  }
  LearnerConfig faster = small_config(dir_);
  faster.snn.training.optimiser.lr = 0.5;
  SnnLearner f(faster, TaskConfig{});
  try {
    f.resume();
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("another snn.training section"));
  }
  LearnerConfig bigger = small_config(dir_);
  bigger.snn.model.neurons = 9;
  SnnLearner b(bigger, TaskConfig{});
  EXPECT_THROW(b.resume(), snn::CheckpointError);
}

TEST_F(SnnLearnerTest, ACheckpointFromBeforeTheRateDecayResumesAndOneWithAnotherRateIsRefused) {
  SnnLearner l(small_config(dir_), TaskConfig{});
  l.start_fresh();
  EpisodeRecorder r;
  run(l, r, 2);
  // Rewrite the checkpoint as a build without the decay's keys wrote it.
  const auto path = l.checkpoint_dir() / "training_state.safetensors";
  auto c = snn::decode_training_checkpoint(snn::read_file_bytes(path));
  const auto rewrite = [&](double lr) {
    YAML::Node t = YAML::Load(c.training_config);
    for (const char* key : {"lr_decay_start_episode", "lr_decay_episodes", "lr_final"}) {
      ASSERT_TRUE(t["optimiser"].remove(key)) << key;
    }
    t["optimiser"]["lr"] = lr;
    YAML::Emitter e;
    e << YAML::Flow << t;
    snn::SnnTrainingCheckpoint old = c;
    old.training_config = e.c_str();
    snn::write_file_atomic(path, snn::encode_training_checkpoint(old));
  };
  rewrite(small_config(dir_).snn.training.optimiser.lr);
  SnnLearner resumed(small_config(dir_), TaskConfig{});
  EXPECT_NO_THROW(resumed.resume());
  EXPECT_EQ(resumed.trainer().episodes(), 2U);

  rewrite(2.0 * small_config(dir_).snn.training.optimiser.lr);
  SnnLearner other(small_config(dir_), TaskConfig{});
  EXPECT_THAT([&] { other.resume(); },
              testing::ThrowsMessage<std::runtime_error>(HasSubstr("another snn.training section")));
}

// A full disk under the log (here /dev/full): the checkpoint refuses to count an episode whose
// log line never reached the disk, says so, and writes nothing.
TEST_F(SnnLearnerTest, ALogThatCannotBeWrittenStopsTheCheckpointWithAClearMessage) {
  LearnerConfig cfg = small_config(dir_, 3);
  SnnLearner l(cfg, TaskConfig{});
  std::filesystem::create_directories(dir_);
  std::filesystem::create_symlink("/dev/full", l.log_path());
  l.start_fresh();
  EpisodeRecorder r;
  try {
    run(l, r, 1);
    FAIL() << "the checkpoint went ahead without its log line";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("cannot checkpoint after 1 episodes"));
    EXPECT_THAT(e.what(), HasSubstr(l.log_path().string() + ": write failed: No space left on device"));
    EXPECT_THAT(e.what(), HasSubstr("--resume"));
  }
  EXPECT_FALSE(std::filesystem::exists(l.checkpoint_dir() / "training_state.safetensors"));
}

// N fake workers: the samples an episode brings back depend on its plan and on the weights
// version it was pinned to (as a flown SNN episode's do), and the workers finish in an order
// drawn from `order_seed`. `lose`: the index whose first flight dies with its worker.
class SnnLearnerWorkersTest : public SnnLearnerTest {
 protected:
  static std::uint32_t run_workers(SnnLearner& l, std::uint32_t workers, std::uint64_t order_seed,
                                   std::uint32_t stop_after = 1000, std::int64_t lose = -1) {
    std::vector<Attempt> busy;
    std::mt19937_64 order(order_seed);
    bool lost_once = false;
    std::uint32_t flown = 0;
    while (!l.done() && l.episodes_handled() < stop_after) {
      while (busy.size() < workers) {
        const auto a = l.next_assignment();
        if (!a) break;
        EpisodePlan pinned = l.plan_at(a->index);
        pinned.seed ^= 0x9E3779B97F4A7C15ULL * a->weights_version;
        Attempt at;
        at.index = a->index;
        at.episode_id = a->index * 100 + l.attempt_of(a->index);
        at.weights_version = a->weights_version;
        at.status = fly(pinned, at.recorder, at.episode_id);
        busy.push_back(std::move(at));
      }
      if (busy.empty()) {
        ADD_FAILURE() << "stalled at " << l.episodes_handled();
        return flown;
      }
      const std::size_t k = order() % busy.size();
      Attempt done = std::move(busy[k]);
      busy.erase(busy.begin() + static_cast<std::ptrdiff_t>(k));
      ++flown;
      if (static_cast<std::int64_t>(done.index) == lose && !lost_once) {
        lost_once = true;
        l.attempt_lost(done.index);
        continue;
      }
      l.attempt_finished(std::move(done));
      while (l.episodes_handled() < stop_after) {
        const auto v = l.judge_next();
        if (!v) break;
        if (*v == Verdict::Retry) continue;
        if (l.publish_due()) (void)l.publish();
        if (l.checkpoint_due()) l.checkpoint();
      }
    }
    return flown;
  }
  // Every line's index, weights version and loss (wall times differ between runs).
  static std::vector<std::string> trained_lines(const std::filesystem::path& log) {
    std::vector<std::string> out;
    for (const auto& line : lines(log)) {
      const auto j = nlohmann::json::parse(line);
      out.push_back(nlohmann::json{{"index", j["index"]}, {"attempt", j["attempt"]}, {"v", j["weights_version"]},
                                   {"loss", j.value("loss", nlohmann::json())}}
                        .dump());
    }
    return out;
  }
  SnnLearner started(const std::filesystem::path& dir, std::uint32_t workers, std::uint32_t episodes = 8) {
    LearnerConfig cfg = small_config(dir, episodes);
    cfg.workers = workers;
    return SnnLearner(cfg, TaskConfig{});
  }
};

TEST_F(SnnLearnerWorkersTest, TwoWorkersFinishingInAnyOrderTrainTheSameWeightsInEpisodeOrder) {
  SnnLearner ref = started(dir_ / "ref", 2);
  ref.start_fresh();
  (void)ref.announce();
  run_workers(ref, 2, 1);
  ASSERT_TRUE(ref.done());
  const auto ref_lines = trained_lines(ref.log_path());
  ASSERT_EQ(ref_lines.size(), 8U);
  for (std::uint32_t i = 0; i < 8; ++i) {
    const auto j = nlohmann::json::parse(ref_lines[i]);
    EXPECT_EQ(j["index"], i) << "trained in episode order";
    // Version 1 is announced; one more after each episode: plan i flies the one after i - 2.
    EXPECT_EQ(j["v"], i < 2 ? 1U : i) << i;
  }
  for (std::uint64_t seed = 2; seed < 6; ++seed) {
    SnnLearner l = started(dir_ / std::to_string(seed), 2);
    l.start_fresh();
    (void)l.announce();
    run_workers(l, 2, seed);
    EXPECT_TRUE(l.trainer().params() == ref.trainer().params()) << seed;
    EXPECT_EQ(trained_lines(l.log_path()), ref_lines) << seed;
  }
}

TEST_F(SnnLearnerWorkersTest, OneWorkerThroughTheSchedulerIsTheSerialLoop) {
  SnnLearner serial(small_config(dir_ / "serial", 8), TaskConfig{});
  serial.start_fresh();
  (void)serial.announce();
  EpisodeRecorder r;
  std::uint32_t id = 1;
  while (!serial.done()) {
    EpisodePlan pinned = serial.plan();
    pinned.seed ^= 0x9E3779B97F4A7C15ULL * serial.weights_version();  // the newest: what N = 1 flies
    const auto st = fly(pinned, r, id);
    serial.finish_attempt(st, r, id++);
    if (serial.publish_due()) (void)serial.publish();
    if (serial.checkpoint_due()) serial.checkpoint();
  }
  SnnLearner one = started(dir_ / "one", 1);
  one.start_fresh();
  (void)one.announce();
  run_workers(one, 1, 3);
  EXPECT_TRUE(one.trainer().params() == serial.trainer().params());
  EXPECT_EQ(trained_lines(one.log_path()), trained_lines(serial.log_path()));
}

TEST_F(SnnLearnerWorkersTest, APlanWhoseWorkerDiedRunsAgainAndIsTrainedOnceWithTheSameResult) {
  SnnLearner clean = started(dir_ / "clean", 3);
  clean.start_fresh();
  (void)clean.announce();
  run_workers(clean, 3, 7);
  for (std::int64_t lose : {0, 4, 7}) {
    SnnLearner l = started(dir_ / ("lose" + std::to_string(lose)), 3);
    l.start_fresh();
    (void)l.announce();
    EXPECT_EQ(run_workers(l, 3, 7, 1000, lose), 9U) << "eight episodes and the lost flight";
    EXPECT_TRUE(l.trainer().params() == clean.trainer().params()) << lose;
    EXPECT_EQ(trained_lines(l.log_path()), trained_lines(clean.log_path())) << "nothing lost, nothing twice: " << lose;
  }
}

TEST_F(SnnLearnerWorkersTest, AResumedThreeWorkerRunPinsTheSameVersionsAndEndsIdentical) {
  SnnLearner whole = started(dir_ / "whole", 3, 10);
  whole.start_fresh();
  (void)whole.announce();
  run_workers(whole, 3, 5);
  // Cut after 1 (plans 1 and 2 still fly the announced version) and after 4 handled episodes.
  for (std::uint32_t cut : {1U, 4U}) {
    const auto dir = dir_ / ("cut" + std::to_string(cut));
    {
      SnnLearner first = started(dir, 3, 10);
      first.start_fresh();
      (void)first.announce();
      run_workers(first, 3, 5, cut);  // killed with later episodes in flight or finished early
    }
    SnnLearner resumed = started(dir, 3, 10);
    resumed.resume();
    EXPECT_EQ(resumed.episodes_handled(), cut);
    (void)resumed.announce();
    for (const std::uint32_t v : resumed.pinnable_versions()) {
      EXPECT_NO_THROW((void)resumed.published(v)) << "version " << v << " a plan is pinned to is kept";
    }
    run_workers(resumed, 3, 11);
    EXPECT_TRUE(resumed.trainer().params() == whole.trainer().params()) << cut;
    EXPECT_EQ(trained_lines(resumed.log_path()), trained_lines(whole.log_path())) << cut;
  }
}

TEST_F(SnnLearnerWorkersTest, AWorkerCountOutsideOneToEightIsRefusedNamingTheKey) {
  const auto path = dir_ / "learner.yaml";
  std::ofstream(path) << "workers: 9\n";
  try {
    (void)config::load_file<LearnerConfig>(path);
    FAIL() << "workers: 9 was accepted";
  } catch (const std::exception& e) {
    EXPECT_THAT(e.what(), HasSubstr("workers"));
    EXPECT_THAT(e.what(), HasSubstr("1 to 8"));
  }
  std::ofstream(path) << "workers: 0\n";
  EXPECT_THROW((void)config::load_file<LearnerConfig>(path), std::exception);
}

TEST(ProgressLine, ShowsCountsAndAStepWeightedEta) {
  Progress p{250, 1000, 1000.0, 3000.0, 60.0};
  const std::string line = format_progress(p, "loss 0.1");
  EXPECT_THAT(line, HasSubstr("[#####...............]"));
  EXPECT_THAT(line, HasSubstr("250/1000"));
  EXPECT_THAT(line, HasSubstr("25%"));
  EXPECT_THAT(line, HasSubstr("1m00s elapsed"));
  EXPECT_THAT(line, HasSubstr("ETA 3m00s")) << "3000 steps left at 1000 steps per minute";
  EXPECT_THAT(line, HasSubstr("loss 0.1"));
  EXPECT_LE(format_progress(p, std::string(300, 'x')).size(), 100U);
  EXPECT_EQ(format_duration(3725), "1h02m");
  EXPECT_THAT(format_progress(Progress{0, 10, 0, 10, 0}, ""), HasSubstr("ETA ?"));
}

}  // namespace
}  // namespace spikeservo::learner
