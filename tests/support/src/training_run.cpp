#include "spikeservo/testing/training_run.hpp"

#include "spikeservo/testing/service_control.hpp"

#include <gtest/gtest.h>

#include <filesystem>

namespace spikeservo::testing {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

std::vector<std::string> training_services() { return {"physics", "camera", "expert", "snn_inference"}; }

std::map<std::string, std::string> training_args() { return {{"physics", "--set lockstep.await_features=true"}}; }

TrainingRun train_and_evaluate(const ServiceSet& services, const std::string& on_host, const std::string& extra_env) {
  TrainingRun out;
  const std::string env = services.env_prefix() + " " + extra_env + " " + on_host;
  const fs::path train = services.run_dir() / "train", eval = services.run_dir() / "eval";
  const auto learner = run_command(
      env + bin_path("spikeservo_snn_learner") + " --episodes " + std::to_string(kTrainingEpisodes) +
          " --dagger 0.5 --set curriculum.start_steps=" + std::to_string(kTrainingSteps) +
          " --set curriculum.end_steps=" + std::to_string(kTrainingSteps) +
          " --set snn.training.optimiser.lr=0.003 --set connect_timeout_s=30 --run-dir " + shell_quote(train.string()),
      100s);  // an idle run takes a few seconds; 100 s stays inside the callers' ctest TIMEOUTs
  out.logs = learner.err;
  EXPECT_EQ(learner.exit_code, 0) << learner.out << learner.err;
  for (const auto& line : read_jsonl(train / "train_log.jsonl")) {
    if (line["trained"].get<bool>()) {
      out.trained.push_back(line);
    } else {
      ++out.dropped;
    }
  }
  out.weights = read_bytes(train / "checkpoints" / "latest.safetensors");
  // 30 s for each wait: discovery and (secure profiles) authentication take seconds under load.
  const auto evaluate = run_command(
      env + bin_path("spikeservo") + " evaluate --weights " +
          shell_quote((train / "checkpoints" / "latest.safetensors").string()) + " --poses 1 --steps " +
          std::to_string(kEvaluationSteps) + " --seed 9 --frames 0 --out " + shell_quote(eval.string()) +
          " --set connect_timeout_s=30 --set start_timeout_s=30 --set ack_timeout_s=30",
      60s);
  EXPECT_EQ(evaluate.exit_code, 0) << evaluate.out << evaluate.err;
  out.summary = nlohmann::json::parse(BackgroundProcess::read_text(eval / "summary.json"), nullptr, false);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(eval / "runs", ec)) {
    out.runs[e.path().filename().string()] = BackgroundProcess::read_text(e.path());
  }
  return out;
}

void expect_identical_runs(const TrainingRun& spread, const TrainingRun& local) {
  // Every step of every trained episode arrived, on both: no attempt had to be re-run.
  EXPECT_EQ(spread.dropped, 0) << spread.logs;
  EXPECT_EQ(local.dropped, 0) << local.logs;
  ASSERT_EQ(spread.trained.size(), static_cast<std::size_t>(kTrainingEpisodes)) << spread.logs;
  ASSERT_EQ(local.trained.size(), static_cast<std::size_t>(kTrainingEpisodes)) << local.logs;
  int snn_flown = 0;
  for (std::size_t i = 0; i < spread.trained.size(); ++i) {
    const auto& a = spread.trained[i];
    const auto& b = local.trained[i];
    EXPECT_EQ(a["steps_completed"], kTrainingSteps) << a.dump();
    EXPECT_EQ(a["missed_deadlines"], 0) << a.dump();
    EXPECT_EQ(a["index"], b["index"]);
    EXPECT_EQ(a["loss"], b["loss"]) << "episode " << i;
    EXPECT_EQ(a["final_error"], b["final_error"]) << "episode " << i;
    snn_flown += a["snn_steps"].get<int>() > 0;
  }
  EXPECT_GT(snn_flown, 0) << "snn_inference flew physics in some episodes";
  ASSERT_FALSE(spread.weights.empty());
  EXPECT_TRUE(spread.weights == local.weights) << "the trained weights differ";

  ASSERT_FALSE(spread.summary.is_discarded());
  ASSERT_EQ(spread.summary["runs"].size(), 2U);
  for (const auto& run : spread.summary["runs"]) {
    EXPECT_EQ(run["missing_samples"], 0) << run.dump();
    EXPECT_EQ(run["steps"], kEvaluationSteps) << run.dump();
  }
  ASSERT_EQ(spread.runs.size(), 2U);
  EXPECT_EQ(spread.runs, local.runs) << "every flown step (state, commands, features, spikes) is identical";
}

}  // namespace spikeservo::testing
