// Hot paths of the SNN core: one inference control step (T = 8 internal steps, 128 LIF neurons)
// and one 600-step training episode (forward, BPTT, Adam), plus the spike and synaptic-operation
// counts per control step against a dense ANN of the same layer sizes (docs/snn.md, "Cost"); and
// the exported C module's step against SnnPolicy's on the same recorded evaluation
// (docs/onboard.md).
#include "spikeservo/common/process_tuning.hpp"
#include "spikeservo/common/rng.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/snn/csv_table.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_policy.hpp"
#include "spikeservo/snn/snn_trainer.hpp"
#include "spikeservo_policy.h"

#include <benchmark/benchmark.h>
#include "spikeservo/common/benchmark_main.hpp"

#include <cmath>
#include <memory>

namespace spikeservo::snn {
namespace {

constexpr Eigen::Index kEpisodeSteps = 600;

// A visual-servo-like episode (smoothly relaxing image offsets and scale) and a smooth expert.
SnnBptt<float>::ObsSeq servo_obs(std::uint64_t seed) {
  Rng rng(seed);
  SnnBptt<float>::ObsSeq o(kObsDim, kEpisodeSteps);
  const double dx0 = rng.uniform(-0.8, 0.8), dy0 = rng.uniform(-0.5, 0.5), s0 = rng.uniform(0.05, 0.3);
  for (Eigen::Index t = 0; t < kEpisodeSteps; ++t) {
    const double e = std::exp(-static_cast<double>(t) / 90.0);
    o.col(t) << 1.0F, static_cast<float>(dx0 * e), static_cast<float>(dy0 * e), static_cast<float>(0.6 - (0.6 - s0) * e),
        static_cast<float>(-dx0 * e / 4.5), static_cast<float>(-dy0 * e / 4.5);
  }
  return o;
}

SnnBptt<float>::CmdSeq servo_expert(const SnnBptt<float>::ObsSeq& o) {
  SnnBptt<float>::CmdSeq y(kCmdDim, o.cols());
  for (Eigen::Index t = 0; t < o.cols(); ++t) {
    y.col(t) << 0.35F * std::tanh(3.0F * (0.6F - o(3, t))), -0.35F * std::tanh(1.5F * o(1, t)),
        -0.25F * std::tanh(2.0F * o(2, t));
  }
  return y;
}

void set_cost_counters(benchmark::State& state, const SnnModelConfig& m, double spikes_per_step) {
  const double fc1 = kObsDim * m.proj_hidden, fc2 = m.proj_hidden * m.neurons, ro = m.neurons * kCmdDim;
  state.counters["spikes_per_step"] = spikes_per_step;
  state.counters["rate"] = spikes_per_step / (m.neurons * m.internal_steps);
  // Event-driven synaptic operations: each spike adds its readout column (fan-out 3).
  state.counters["readout_sops"] = spikes_per_step * kCmdDim;
  // The projection is dense and runs once per control step (x_t is the same for all T steps).
  state.counters["dense_macs"] = fc1 + fc2;
  state.counters["lif_updates"] = m.neurons * m.internal_steps;
  state.counters["ann_macs"] = fc1 + fc2 + ro;
}

// Arg 0: the paper's memoryless readout; 1: the default leaky output (docs/snn.md).
SnnConfig bench_config(const benchmark::State& state) {
  SnnConfig cfg;
  if (state.range(0) == 0) cfg.model.output_decay = 0.0;
  return cfg;
}

void BM_InferenceStep(benchmark::State& state) {
  const SnnModelConfig m = bench_config(state).model;
  SnnPolicy<float> policy(std::make_shared<const SnnModel<float>>(m, SnnParams<float>::pytorch_default(m, 1)));
  const auto obs = servo_obs(7);
  Eigen::Index t = 0;
  std::uint64_t spikes = 0, steps = 0;
  for (auto _ : state) {
    if (t == kEpisodeSteps) {
      t = 0;
      policy.reset();
    }
    const SnnStep<float> s = policy.step(obs.col(t++));
    benchmark::DoNotOptimize(s);
    spikes += s.spikes;
    ++steps;
  }
  state.SetItemsProcessed(state.iterations());
  set_cost_counters(state, m, static_cast<double>(spikes) / static_cast<double>(steps));
}
BENCHMARK(BM_InferenceStep)->ArgName("leaky")->Arg(0)->Arg(1);

// An episode's first step: reset() and one step(), which with model.prime_steps N runs N more
// steps on that observation first (docs/snn.md, "Primed start"). Arg: N (0: from rest). The main
// job's model (three stages of 0.75, tau_syn_inv 20 /s).
void BM_FirstStepPrimed(benchmark::State& state) {
  SnnModelConfig m;
  m.output_stages = 3;
  m.output_decay = 0.75;
  m.tau_syn_inv_per_s = 20.0;
  m.prime_steps = static_cast<int>(state.range(0));
  SnnPolicy<float> policy(std::make_shared<const SnnModel<float>>(m, SnnParams<float>::pytorch_default(m, 1)));
  const auto obs = servo_obs(7);
  for (auto _ : state) {
    policy.reset();
    const SnnStep<float> s = policy.step(obs.col(0));
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_FirstStepPrimed)->ArgName("prime_steps")->Arg(0)->Arg(25);

// The recorded evaluation of test/data/onboard (the weights the exported module was built from),
// clamped as snn_inference clamps it.
std::vector<std::array<float, kObsDim>> recorded_obs() {
  constexpr std::array<std::string_view, 6> header{"q", "dx", "dy", "s", "gx", "gy"};
  const Eigen::MatrixXd csv = read_csv(SNN_ONBOARD_OBS, header);
  std::vector<std::array<float, kObsDim>> out(static_cast<std::size_t>(csv.cols()));
  for (Eigen::Index t = 0; t < csv.cols(); ++t) {
    for (int j = 0; j < kObsDim; ++j) out[static_cast<std::size_t>(t)][static_cast<std::size_t>(j)] = static_cast<float>(csv(j, t));
    clamp_observation(out[static_cast<std::size_t>(t)]);
  }
  return out;
}

// SnnPolicy<float> and the exported C (host-compiled, -O2 -ffp-contract=off) on the same weights
// and observations, episode after episode.
void BM_RecordedStepSnnPolicy(benchmark::State& state) {
  const SnnWeights w = load_weights(SNN_ONBOARD_WEIGHTS);
  SnnPolicy<float> policy(std::make_shared<const SnnModel<float>>(w.model, w.params));
  const auto obs = recorded_obs();
  std::size_t t = 0;
  std::uint64_t spikes = 0;
  for (auto _ : state) {
    if (t == obs.size()) {
      t = 0;
      policy.reset();
    }
    const SnnStep<float> s = policy.step(Eigen::Map<const ObsVec<float>>(obs[t++].data()));
    benchmark::DoNotOptimize(s);
    spikes += s.spikes;
  }
  state.counters["spikes_per_step"] = static_cast<double>(spikes) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RecordedStepSnnPolicy);

void BM_RecordedStepExportedC(benchmark::State& state) {
  const auto obs = recorded_obs();
  spikeservo_policy_state s;
  spikeservo_policy_reset(&s);
  std::size_t t = 0;
  std::uint64_t spikes = 0;
  for (auto _ : state) {
    if (t == obs.size()) {
      t = 0;
      spikeservo_policy_reset(&s);
    }
    float cmd[3];
    spikes += spikeservo_policy_step(&s, obs[t++].data(), cmd);
    benchmark::DoNotOptimize(cmd);
  }
  state.counters["spikes_per_step"] = static_cast<double>(spikes) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_RecordedStepExportedC);

void BM_TrainEpisode600(benchmark::State& state) {
  const SnnConfig cfg = bench_config(state);
  SnnTrainer<float> trainer(cfg, SnnParams<float>::pytorch_default(cfg.model, 1));
  trainer.engine().reserve(kEpisodeSteps);
  const auto obs = servo_obs(3);
  const auto y = servo_expert(obs);
  double rbar = 0;
  for (auto _ : state) {
    const SnnLoss<float> loss = trainer.train_episode(obs, y);
    benchmark::DoNotOptimize(loss);
    rbar = loss.rbar;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["rbar"] = rbar;
}
BENCHMARK(BM_TrainEpisode600)->ArgName("leaky")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The two halves of a training episode, to see where the time goes.
void BM_ForwardEpisode600(benchmark::State& state) {
  const SnnConfig cfg;
  SnnBptt<float> engine(cfg.model, cfg.training);
  engine.reserve(kEpisodeSteps);
  const auto params = SnnParams<float>::pytorch_default(cfg.model, 1);
  const auto obs = servo_obs(3);
  for (auto _ : state) {
    engine.forward(params, obs);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ForwardEpisode600)->Unit(benchmark::kMillisecond);

void BM_BackwardEpisode600(benchmark::State& state) {
  const SnnConfig cfg;
  SnnBptt<float> engine(cfg.model, cfg.training);
  engine.reserve(kEpisodeSteps);
  const auto params = SnnParams<float>::pytorch_default(cfg.model, 1);
  const auto obs = servo_obs(3);
  const auto y = servo_expert(obs);
  SnnParams<float> grad = SnnParams<float>::zeros(cfg.model);
  engine.forward(params, obs);
  for (auto _ : state) {
    benchmark::DoNotOptimize(engine.backward(y, grad));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_BackwardEpisode600)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace spikeservo::snn

SPIKESERVO_BENCHMARK_MAIN()
