// The exported C module, compiled for the host as C99 with -ffp-contract=off (its generated source
// is in the build tree), against SnnPolicy<float> on the observations of a real evaluation run
// (test/data/onboard: README.md says which run).
//
// Tolerance. The module's exp has Eigen's rounding sequence, so the projection, every LIF state
// and every spike are bit-identical to SnnPolicy: spike counts must be equal at every step. Its
// tanh is its own (glibc's tanhf is not portable to the MCU); the two differ by at most
// kTanhUlp ulp, i.e. |d tanh| <= kTanhUlp * 2^-24 (values below 1), times v_max <= 0.4 m/s, and
// the leaky stages are a convex average that does not grow it: under 1e-7 m/s. 1e-6 m/s leaves
// a margin of ten and more, and is five orders of magnitude below the commands' range.
#include "c_module_probe.h"
#include "paper_readout.h"
#include "spikeservo/common/types.hpp"
#include "spikeservo/snn/csv_table.hpp"
#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_policy.hpp"
#include "spikeservo_policy.h"
#include "two_stages.h"

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace spikeservo::snn {
namespace {

constexpr double kCommandTolerance_mps = 1e-6;
constexpr std::uint32_t kTanhUlp = 2;

constexpr std::array<std::string_view, 6> kObsHeader{"q", "dx", "dy", "s", "gx", "gy"};

using Obs = std::array<float, kObsDim>;

// The recorded evaluation, then observations no camera sends (the clamp): non-finite and out of
// range components, a negative zero and a subnormal.
std::vector<Obs> recorded_observations() {
  const Eigen::MatrixXd csv = read_csv(SNN_ONBOARD_OBS, kObsHeader);
  std::vector<Obs> out;
  for (Eigen::Index t = 0; t < csv.cols(); ++t) {
    Obs o;
    for (int j = 0; j < kObsDim; ++j) o[static_cast<std::size_t>(j)] = static_cast<float>(csv(j, t));
    out.push_back(o);
  }
  const float inf = std::numeric_limits<float>::infinity();
  out.push_back({std::numeric_limits<float>::quiet_NaN(), 2.0F, -3.0F, inf, -inf, 0.5F});
  out.push_back({1.5F, -1.5F, 1e30F, -0.0F, -1e-40F, 7.0F});
  out.push_back({0.5F, 0.1F, -0.1F, 0.3F, 0.0F, 0.0F});
  return out;
}

std::shared_ptr<const SnnModel<float>> load_model(const char* path) {
  const SnnWeights w = load_weights(path);
  return std::make_shared<const SnnModel<float>>(w.model, w.params);
}

struct Comparison {
  std::size_t steps = 0;
  std::uint64_t spikes = 0;
  std::size_t spike_mismatches = 0;
  double max_command_diff_mps = 0;
  std::size_t at_limit = 0;  // module commands exactly at a non-zero model.command_limit_mps
};

// Runs SnnPolicy (fed the camera's clamp, as snn_inference does) and the module side by side.
template <class State, class Reset, class Step>
Comparison compare(const char* weights, Reset reset, Step step) {
  SnnPolicy<float> policy(load_model(weights));
  State state;
  reset(&state);
  Comparison c;
  for (const Obs& o : recorded_observations()) {
    Obs clamped = o;
    clamp_observation(clamped);
    const SnnStep<float> want = policy.step(Eigen::Map<const ObsVec<float>>(clamped.data()));
    float cmd[3];
    const std::uint32_t spikes = step(&state, o.data(), cmd);
    if (spikes != want.spikes) {
      ADD_FAILURE() << "step " << c.steps << ": " << spikes << " spikes, SnnPolicy " << want.spikes;
      ++c.spike_mismatches;
    }
    const auto& limit = policy.model().command_limit_mps();
    for (int j = 0; j < kCmdDim; ++j) {
      const double d = std::abs(static_cast<double>(cmd[j]) - static_cast<double>(want.v_cmd_mps(j)));
      c.max_command_diff_mps = std::max(c.max_command_diff_mps, d);
      if (limit[j] > 0.0F && std::abs(cmd[j]) == limit[j]) ++c.at_limit;
    }
    c.spikes += spikes;
    ++c.steps;
  }
  return c;
}

TEST(ExportedCModule, TheTrainedModuleFiresSnnPoliciesSpikesAtEveryStepOfARecordedEvaluation) {
  const Comparison c = compare<spikeservo_policy_state>(SNN_ONBOARD_WEIGHTS, spikeservo_policy_reset, spikeservo_policy_step);
  EXPECT_GE(c.steps, 100U);
  EXPECT_EQ(c.spike_mismatches, 0U);
  EXPECT_GT(c.spikes, c.steps) << "the recorded run should make the layer spike";
  EXPECT_LE(c.max_command_diff_mps, kCommandTolerance_mps);
  RecordProperty("max_command_diff_mps", std::to_string(c.max_command_diff_mps));
  std::printf("trained module: %zu steps, %llu spikes, max |command - SnnPolicy| = %.3g m/s\n", c.steps,
              static_cast<unsigned long long>(c.spikes), c.max_command_diff_mps);
}

// The run itself: snn_inference (SnnPolicy in a service) flew these spikes and commands from these
// observations; the module, fed the same observations from a reset state, answers the same.
TEST(ExportedCModule, TheTrainedModuleAnswersWhatSnnInferenceFlewInTheRecordedRun) {
  constexpr std::array<std::string_view, 4> header{"spikes", "vx", "vy", "vz"};
  const Eigen::MatrixXd flown = read_csv(SNN_ONBOARD_FLOWN, header);
  const Eigen::MatrixXd obs = read_csv(SNN_ONBOARD_OBS, kObsHeader);
  ASSERT_EQ(flown.cols(), obs.cols());
  spikeservo_policy_state s;
  spikeservo_policy_reset(&s);
  double worst = 0;
  for (Eigen::Index t = 0; t < obs.cols(); ++t) {
    float o[6], cmd[3];
    for (int j = 0; j < kObsDim; ++j) o[j] = static_cast<float>(obs(j, t));
    const std::uint32_t spikes = spikeservo_policy_step(&s, o, cmd);
    ASSERT_EQ(spikes, static_cast<std::uint32_t>(flown(0, t))) << "step " << t;
    for (int j = 0; j < kCmdDim; ++j) worst = std::max(worst, std::abs(static_cast<double>(cmd[j]) - flown(1 + j, t)));
  }
  EXPECT_LE(worst, kCommandTolerance_mps);
  std::printf("against the flown run: %lld steps, max |command - flown| = %.3g m/s\n", static_cast<long long>(obs.cols()), worst);
}

TEST(ExportedCModule, ThePapersMemorylessReadoutMatchesSnnPolicy) {
  const Comparison c = compare<paper_readout_state>(SNN_PAPER_READOUT_WEIGHTS, paper_readout_reset, paper_readout_step);
  EXPECT_EQ(c.spike_mismatches, 0U);
  EXPECT_GT(c.spikes, 0U);
  EXPECT_LE(c.max_command_diff_mps, kCommandTolerance_mps);
}

TEST(ExportedCModule, TwoLeakyStagesAtOddSizesWithANonZeroLeakANegativeResetAndAPrimedStartMatchSnnPolicy) {
  ASSERT_GT(load_model(SNN_TWO_STAGES_WEIGHTS)->config().prime_steps, 0) << "two_stages.yaml must prime";
  const Comparison c = compare<two_stages_state>(SNN_TWO_STAGES_WEIGHTS, two_stages_reset, two_stages_step);
  EXPECT_EQ(c.spike_mismatches, 0U);
  EXPECT_GT(c.at_limit, 0U) << "the command limit (two_stages.yaml) must clip some steps";
  EXPECT_GT(c.spikes, 0U);
  EXPECT_LE(c.max_command_diff_mps, kCommandTolerance_mps);
}

TEST(ExportedCModule, ResetStartsEveryEpisodeFromTheSameState) {
  const auto obs = recorded_observations();
  spikeservo_policy_state s;
  std::vector<std::array<float, 3>> first;
  for (int episode = 0; episode < 2; ++episode) {
    spikeservo_policy_reset(&s);
    for (std::size_t t = 0; t < 50; ++t) {
      std::array<float, 3> cmd{};
      spikeservo_policy_step(&s, obs[t].data(), cmd.data());
      if (episode == 0) {
        first.push_back(cmd);
      } else {
        ASSERT_EQ(std::memcmp(cmd.data(), first[t].data(), sizeof cmd), 0) << "step " << t;
      }
    }
  }
}

// A primed module primes again after each reset, on that episode's own first observation.
TEST(ExportedCModule, APrimedModulePrimesAgainAfterEachResetOnItsFirstObservation) {
  const auto obs = recorded_observations();
  SnnPolicy<float> policy(load_model(SNN_TWO_STAGES_WEIGHTS));
  two_stages_state s;
  std::uint64_t spikes = 0;
  for (const std::size_t first : {std::size_t{0}, std::size_t{40}, std::size_t{0}}) {
    policy.reset();
    two_stages_reset(&s);
    for (std::size_t t = first; t < first + 30; ++t) {
      Obs clamped = obs[t];
      clamp_observation(clamped);
      const SnnStep<float> want = policy.step(Eigen::Map<const ObsVec<float>>(clamped.data()));
      float cmd[3];
      const std::uint32_t got = two_stages_step(&s, obs[t].data(), cmd);
      ASSERT_EQ(got, want.spikes) << "episode from " << first << ", step " << t;
      for (int j = 0; j < kCmdDim; ++j) ASSERT_NEAR(cmd[j], want.v_cmd_mps(j), kCommandTolerance_mps);
      spikes += got;
    }
  }
  EXPECT_GT(spikes, 0U);
}

TEST(ExportedCModule, ANonFiniteObservationComponentIsTakenAsZero) {
  spikeservo_policy_state a, b;
  spikeservo_policy_reset(&a);
  spikeservo_policy_reset(&b);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float with_nan[6] = {0.9F, nan, 0.1F, std::numeric_limits<float>::infinity(), 0.2F, -0.1F};
  const float with_zero[6] = {0.9F, 0.0F, 0.1F, 0.0F, 0.2F, -0.1F};
  float ca[3], cb[3];
  EXPECT_EQ(spikeservo_policy_step(&a, with_nan, ca), spikeservo_policy_step(&b, with_zero, cb));
  EXPECT_EQ(std::memcmp(ca, cb, sizeof ca), 0);
  for (const float v : ca) EXPECT_TRUE(std::isfinite(v));
}

// The module's weights are the file's, bit for bit (decimal literals that read back exactly).
TEST(ExportedCModule, TheCompiledWeightsAreTheFilesWeightsBitForBit) {
  const SnnWeights w = load_weights(SNN_ONBOARD_WEIGHTS);
  const auto& p = w.params;
  const auto same = [](float a, float b) { return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b); };
  std::size_t checked = 0;
  for (Eigen::Index r = 0; r < p.fc1_weight.rows(); ++r) {
    for (Eigen::Index c = 0; c < p.fc1_weight.cols(); ++c, ++checked) {
      ASSERT_TRUE(same(probe_module_fc1_weight()[r * p.fc1_weight.cols() + c], p.fc1_weight(r, c))) << r << "," << c;
    }
  }
  for (Eigen::Index r = 0; r < p.fc2_weight.rows(); ++r) {
    for (Eigen::Index c = 0; c < p.fc2_weight.cols(); ++c, ++checked) {
      ASSERT_TRUE(same(probe_module_fc2_weight()[r * p.fc2_weight.cols() + c], p.fc2_weight(r, c))) << r << "," << c;
    }
  }
  for (Eigen::Index n = 0; n < p.readout_weight.cols(); ++n) {
    for (int j = 0; j < kCmdDim; ++j, ++checked) {
      ASSERT_TRUE(same(probe_module_readout_weight()[n * kCmdDim + j], p.readout_weight(j, n))) << n << "," << j;
    }
  }
  for (Eigen::Index r = 0; r < p.ln_weight.size(); ++r, ++checked) ASSERT_TRUE(same(probe_module_ln_weight()[r], p.ln_weight(r)));
  EXPECT_EQ(checked, static_cast<std::size_t>(p.fc1_weight.size() + p.fc2_weight.size() + p.readout_weight.size() +
                                              p.ln_weight.size()));
}

// Every float in [-100, 100] at a stride (and the edges): the module's exp is Eigen's, bit for bit.
TEST(ExportedCModule, TheModulesExpIsEigensVectorisedExpBitForBit) {
  std::vector<float> xs{0.0F, -0.0F, 88.72F, 88.723F, 88.8F, -88.72F, -88.723F, -87.4F, -89.0F, 1e-30F, -1e-30F};
  for (std::uint32_t u = 0; u < 0x42C80000U; u += 997) {  // |x| < 100 (0x42C80000 = 100.0f)
    const float x = std::bit_cast<float>(u);
    xs.push_back(x);
    xs.push_back(-x);
  }
  std::size_t differ = 0;
  for (std::size_t k = 0; k < xs.size(); k += 4) {
    Eigen::Array4f in = Eigen::Array4f::Zero();
    for (std::size_t i = 0; i < 4 && k + i < xs.size(); ++i) in(static_cast<Eigen::Index>(i)) = xs[k + i];
    const Eigen::Array4f want = in.exp();
    for (std::size_t i = 0; i < 4 && k + i < xs.size(); ++i) {
      const float got = probe_module_expf(xs[k + i]);
      if (std::bit_cast<std::uint32_t>(got) != std::bit_cast<std::uint32_t>(want(static_cast<Eigen::Index>(i)))) {
        if (++differ < 5) ADD_FAILURE() << "exp(" << xs[k + i] << "): module " << got << ", Eigen " << want(static_cast<Eigen::Index>(i));
      }
    }
  }
  EXPECT_EQ(differ, 0U) << "of " << xs.size();
}

std::uint32_t ulp_distance(float a, float b) {
  const auto key = [](float f) {
    const auto u = std::bit_cast<std::int32_t>(f);
    return u < 0 ? std::int64_t{std::numeric_limits<std::int32_t>::min()} - u : std::int64_t{u};
  };
  return static_cast<std::uint32_t>(std::abs(key(a) - key(b)));
}

TEST(ExportedCModule, TheModulesTanhIsWithinTwoUlpOfGlibcs) {
  std::uint32_t worst = 0;
  float worst_x = 0;
  for (std::uint32_t u = 0; u < 0x41400000U; u += 101) {  // |x| < 12
    for (const float x : {std::bit_cast<float>(u), -std::bit_cast<float>(u)}) {
      const std::uint32_t d = ulp_distance(probe_module_tanhf(x), std::tanh(x));
      if (d > worst) {
        worst = d;
        worst_x = x;
      }
    }
  }
  EXPECT_LE(worst, kTanhUlp) << "at x = " << worst_x;
  std::printf("module tanhf vs glibc tanhf: at most %u ulp (at x = %.9g)\n", worst, static_cast<double>(worst_x));
  EXPECT_EQ(probe_module_tanhf(30.0F), 1.0F);
  EXPECT_EQ(probe_module_tanhf(-30.0F), -1.0F);
  EXPECT_EQ(std::bit_cast<std::uint32_t>(probe_module_tanhf(-0.0F)), std::bit_cast<std::uint32_t>(-0.0F));
}

}  // namespace
}  // namespace spikeservo::snn
