// deploy/sweep.sh end to end, in process: recipes against training seeds, one table; a failing
// recipe reported and never averaged; a second invocation keeps what was done.
#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/subprocess.hpp"
#include "spikeservo/testing/temp_dir.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <fstream>
#include <string>

namespace spikeservo {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::ServiceSet;
using testing::shell_quote;

std::string read_text(const std::filesystem::path& p) { return testing::BackgroundProcess::read_text(p); }

TEST(SweepTest, RecipesAgainstSeedsMakeOneTableAFailingRecipeIsReportedNotAveragedAndARerunKeepsTheRuns) {
  const testing::TempDir dir("spikeservo-sweep");
  {
    std::ofstream r(dir / "recipes.txt");
    r << "# two recipes that train, one that cannot\n"
         "main\n"
         "short_memory  model:output_decay=0.5 physics:board_collides=false expert:kp=[1,1,1.5]  # model: learner and snn_inference alike\n"
         "broken  camera:no_such_key=1   # a service key reaches that service's config, which refuses it\n";
  }
  const std::string sweep = "bash " + shell_quote((ServiceSet::source_dir() / "deploy" / "sweep.sh").string()) +
                            " --recipes " + shell_quote((dir / "recipes.txt").string()) +
                            " --seeds 2 --episodes 4 --poses 1 --steps 40 --workers 2 --out " +
                            shell_quote((dir / "out").string());
  const auto first = testing::run_command(sweep, 120s);
  ASSERT_EQ(first.exit_code, 0) << first.out << first.err;
  const auto j = nlohmann::json::parse(read_text(dir / "out" / "sweep.json"));
  ASSERT_EQ(j["recipes"].size(), 3U);
  for (int i : {0, 1}) {
    const auto& r = j["recipes"][i];
    EXPECT_EQ(r["finished"], 2) << r.dump();
    EXPECT_EQ(r["stats"]["success"]["n"], 2) << r.dump();
    EXPECT_TRUE(r["stats"].contains("median_error_x_cm")) << r.dump();
    EXPECT_GT(r["stats"]["median_error_x_cm"]["sd"].get<double>(), 0.0) << "two seeds, two different trainings";
  }
  const auto& broken = j["recipes"][2];
  EXPECT_EQ(broken["name"], "broken");
  EXPECT_EQ(broken["finished"], 0);
  EXPECT_TRUE(broken["stats"].empty()) << "a failed run is never averaged in";
  for (const auto& run : broken["runs"]) EXPECT_THAT(run["status"].get<std::string>(), HasSubstr("no_such_key"));
  const std::string table = read_text(dir / "out" / "sweep.md");
  EXPECT_THAT(table, HasSubstr("| main | 2 of 2 |"));
  EXPECT_THAT(table, HasSubstr("| broken | 0 of 2 |"));
  EXPECT_THAT(table, HasSubstr("not averaged: seed 1: failed: training"));
  // A service override reaches the evaluation too: the expert flies the same pose differently.
  EXPECT_NE(read_text(dir / "out" / "main" / "seed1" / "eval" / "runs" / "pose000_expert.csv"),
            read_text(dir / "out" / "short_memory" / "seed1" / "eval" / "runs" / "pose000_expert.csv"));
  // The two seeds' runs are the trainings the CLI gives for them (deterministic).
  EXPECT_NE(read_text(dir / "out" / "main" / "seed1" / "eval" / "runs" / "pose000_snn.csv"),
            read_text(dir / "out" / "main" / "seed2" / "eval" / "runs" / "pose000_snn.csv"));

  const auto again = testing::run_command(sweep, 120s);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.out, HasSubstr("main seed 2: done (kept)"));
  EXPECT_THAT(again.out, Not(HasSubstr("training 4 episodes")));
  EXPECT_EQ(read_text(dir / "out" / "sweep.md"), table);

  // A run whose evaluation failed: --retry-failed evaluates it again and keeps its training.
  {
    std::ofstream status(dir / "out" / "main" / "seed1" / "status");
    status << "failed: evaluation (made up by the test)\n";
  }
  const auto retried = testing::run_command(sweep + " --retry-failed", 120s);
  ASSERT_EQ(retried.exit_code, 0) << retried.err;
  EXPECT_THAT(retried.out, HasSubstr("main seed 1: evaluating"));
  EXPECT_THAT(retried.out, Not(HasSubstr("main seed 1: training")));
  EXPECT_THAT(retried.out, HasSubstr("broken seed 1: training"));  // a failed training runs again
  EXPECT_EQ(read_text(dir / "out" / "sweep.md"), table) << "the same training, evaluated again, gives the same row";

  const auto bad = testing::run_command(sweep + " --seeds 0", 30s);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.err, HasSubstr("--seeds takes a whole number >= 1, not '0'"));
}

}  // namespace
}  // namespace spikeservo
