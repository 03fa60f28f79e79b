#pragma once
// The multi-host tests' workload: a short training (the learner and snn_inference in the loop,
// DAgger 0.5) and an evaluation of its result, run against a ServiceSet wherever its services are
// placed, and compared bit for bit with the same run on one host.

#include "spikeservo/testing/service_set.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace spikeservo::testing {

struct TrainingRun {
  std::vector<nlohmann::json> trained;      // train_log lines of trained episodes
  int dropped = 0;                          // attempts re-run because a sample came late
  std::vector<std::uint8_t> weights;        // final checkpoint, byte for byte
  nlohmann::json summary;                   // the evaluation's summary.json
  std::map<std::string, std::string> runs;  // runs/*.csv by file name
  std::string logs;                         // for failure messages
};

inline constexpr int kTrainingEpisodes = 6;
inline constexpr int kTrainingSteps = 60;
inline constexpr int kEvaluationSteps = 80;

// The services the run needs, and their arguments (physics waits for the camera every step).
std::vector<std::string> training_services();
std::map<std::string, std::string> training_args();

// Trains kTrainingEpisodes episodes of kTrainingSteps steps, then evaluates the result from one
// pose, against `services` (started with training_services() and training_args()). The learner
// and the evaluator run with `services`' environment plus `extra_env` ("NAME=value ..."), prefixed
// by `on_host` (e.g. NetnsHosts::on("h3"), or "" for this host's own network). With `workers` > 1
// both drive that many worker sets (namespaces w1..wN; the ServiceSet started with --workers N).
TrainingRun train_and_evaluate(const ServiceSet& services, const std::string& on_host = "",
                               const std::string& extra_env = "", std::uint32_t workers = 1);
// The same training and evaluation with `spikeservo train/evaluate --in-process` (N closed loops
// on threads, no DDS), in `dir`.
TrainingRun train_and_evaluate_in_process(const std::filesystem::path& dir, std::uint32_t workers);

// gtest expectations: both runs saw every step of every episode without a missed deadline and
// without a dropped attempt, some episodes were flown by the SNN, and their losses, trained
// weights (byte for byte) and every recorded evaluation step (states, both controllers' commands,
// features, spikes) are identical.
void expect_identical_runs(const TrainingRun& spread, const TrainingRun& local);

}  // namespace spikeservo::testing
