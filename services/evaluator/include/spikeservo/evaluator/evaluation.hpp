#pragma once
// `spikeservo evaluate`, whatever flies it: the expert and the SNN, each alone, from the same
// seeded poses, spread over N workers (an EvalFleet: worker sets over DDS, or closed loops in
// process). The runs are fixed by the poses and the weights, so nothing recorded depends on N or
// on the fleet: every run's CSV is the same byte for byte. Writes out/runs/pose<i>_<controller>.csv,
// out/frames/ (pose 0), out/summary.json and out/summary.md.

#include "spikeservo/common/world_config.hpp"
#include "spikeservo/evaluator/eval_metrics.hpp"
#include "spikeservo/evaluator/eval_recording.hpp"
#include "spikeservo/snn/snn_config.hpp"

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace spikeservo::evaluator {

struct EvaluateOptions {
  std::filesystem::path weights;  // flown by snn_inference for every SNN run (published to it)
  std::uint32_t poses = 50;
  std::uint64_t seed = 1000;      // held-out: pose i is drawn from derive_seed(seed, 201 + 1000 i)
  std::uint32_t steps = 600;
  std::filesystem::path out = "eval";
  std::uint32_t workers = 1;      // worker sets flying runs at once (namespaces w1..wN for N > 1)
  bool in_process = false;        // closed loops in this process, one thread per worker, no DDS
  double connect_timeout_s = 30.0;
  double sample_grace_s = 5.0;    // after FINISHED, for the camera's and the SNN's last samples
  // CameraImage samples (rate-limited by the camera) kept from each controller's run of the first
  // pose, annotated, as out/frames/pose000_<controller>_step<k>.png for the report; 0 = none.
  std::uint32_t frames_per_run = 8;
};

// The network sizes the energy estimate needs, from the model snn_inference flies.
EvalConfig eval_config_for(const snn::SnnModelConfig& model);

// The weights to evaluate, checked against the model (a bad file: config::ConfigError, nothing
// flown), with a version derived from the content: evaluating the same file twice is a
// duplicate, not a swap.
SnnWeightsUpdate evaluation_weights(const std::filesystem::path& file, const snn::SnnModelConfig& model);

// N workers that fly one run each at a time.
class EvalFleet {
 public:
  struct Flown {
    std::uint32_t worker = 0;
    std::size_t job = 0;
    std::optional<EvalRun> run;  // nullopt: it could not be recorded (the fleet logged why)
    EvalFrames frames;
  };
  virtual ~EvalFleet() = default;
  [[nodiscard]] virtual std::uint32_t size() const = 0;
  // Starts `job` (index `index` of the evaluation) on `worker`, which is free.
  virtual void fly(std::uint32_t worker, std::size_t index, const EvalJob& job) = 0;
  // Waits until a run started by fly() ends; nullopt when interrupted (a signal).
  virtual std::optional<Flown> next() = 0;
};

// Flies every run on the fleet (the next run to the first free worker), writes each run as it
// comes and the summary at the end, and prints one line per pose in pose order. Returns 0 when
// every run was recorded, 3 when one could not be (or on a signal): the runs recorded stay, no
// summary is written. `weights_version` is what the SNN runs must have flown at every step.
int evaluate(const EvaluateOptions& o, const TaskConfig& task, const EvalConfig& cfg, std::uint32_t weights_version,
             EvalFleet& fleet);

}  // namespace spikeservo::evaluator
