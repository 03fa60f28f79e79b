#include "spikeservo/testing/training_run.hpp"

#include "spikeservo/testing/service_control.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

namespace spikeservo::testing {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

std::vector<std::string> training_services() { return {"physics", "camera", "expert", "snn_inference"}; }

std::map<std::string, std::string> training_args() { return {{"physics", "--set lockstep.await_features=true"}}; }

namespace {

std::string training_flags(const fs::path& run_dir, std::uint32_t workers) {
  return " --workers " + std::to_string(workers) + " --episodes " + std::to_string(kTrainingEpisodes) +
         " --dagger 0.5 --set curriculum.start_steps=" + std::to_string(kTrainingSteps) +
         " --set curriculum.end_steps=" + std::to_string(kTrainingSteps) +
         " --set snn.training.optimiser.lr=0.003 --run-dir " + shell_quote(run_dir.string());
}

std::string evaluation_flags(const fs::path& weights, const fs::path& out, std::uint32_t workers) {
  return " evaluate --workers " + std::to_string(workers) + " --weights " + shell_quote(weights.string()) +
         " --poses 1 --steps " + std::to_string(kEvaluationSteps) + " --seed 9 --frames 0 --out " +
         shell_quote(out.string());
}

// Runs `train` and then `evaluate` (commands writing into `dir`/train and `dir`/eval) and reads what
// they wrote.
TrainingRun collect(const std::function<CommandResult(const fs::path&)>& train,
                    const std::function<CommandResult(const fs::path&, const fs::path&)>& evaluate, const fs::path& dir) {
  TrainingRun out;
  const fs::path train_dir = dir / "train", eval_dir = dir / "eval";
  const auto learner = train(train_dir);
  out.logs = learner.err;
  EXPECT_EQ(learner.exit_code, 0) << learner.out << learner.err;
  for (const auto& line : read_jsonl(train_dir / "train_log.jsonl")) {
    if (line["trained"].get<bool>()) {
      out.trained.push_back(line);
    } else {
      ++out.dropped;
    }
  }
  out.weights = read_bytes(train_dir / "checkpoints" / "latest.safetensors");
  const auto evaluation = evaluate(train_dir / "checkpoints" / "latest.safetensors", eval_dir);
  EXPECT_EQ(evaluation.exit_code, 0) << evaluation.out << evaluation.err;
  out.summary = nlohmann::json::parse(BackgroundProcess::read_text(eval_dir / "summary.json"), nullptr, false);
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(eval_dir / "runs", ec)) {
    out.runs[e.path().filename().string()] = BackgroundProcess::read_text(e.path());
  }
  return out;
}

}  // namespace

TrainingRun train_and_evaluate(const ServiceSet& services, const std::string& on_host, const std::string& extra_env,
                               std::uint32_t workers) {
  const std::string env = services.env_prefix() + " " + extra_env + " " + on_host;
  return collect(
      [&](const fs::path& train) {
        // An idle run takes a few seconds; 100 s stays inside the callers' ctest TIMEOUTs.
        return run_command(env + bin_path("spikeservo_snn_learner") + training_flags(train, workers) +
                               " --set connect_timeout_s=30",
                           100s);
      },
      [&](const fs::path& weights, const fs::path& eval) {
        // 30 s for each wait: discovery and (secure profiles) authentication take seconds under load.
        return run_command(env + bin_path("spikeservo") + evaluation_flags(weights, eval, workers) +
                               " --set connect_timeout_s=30 --set start_timeout_s=30 --set ack_timeout_s=30",
                           60s);
      },
      services.run_dir());
}

TrainingRun train_and_evaluate_in_process(const fs::path& dir, std::uint32_t workers) {
  return collect(
      [&](const fs::path& train) {
        return run_command(bin_path("spikeservo") + " train --in-process" + training_flags(train, workers), 60s);
      },
      [&](const fs::path& weights, const fs::path& eval) {
        return run_command(bin_path("spikeservo") + evaluation_flags(weights, eval, workers) + " --in-process", 60s);
      },
      dir);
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
