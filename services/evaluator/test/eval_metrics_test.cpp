#include "spikeservo/evaluator/eval_metrics.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <string>

namespace spikeservo::evaluator {
namespace {

using ::testing::HasSubstr;

const Eigen::Vector3d kTarget{2.0, 0.0, 0.8};

// A straight approach from 1 m short of the target: 0.01 m per step, with a linearly growing
// command (constant second difference 0 except where stated) and a spike rate ramp.
EvalRun approach(CommandSource controller, std::uint32_t steps, double stop_short_m) {
  EvalRun r;
  r.controller = controller;
  r.p0_W = kTarget - Eigen::Vector3d(1.0, 0, 0);
  for (std::uint32_t k = 0; k < steps; ++k) {
    EvalStep s;
    s.step = k;
    s.t_s = 0.04 * k;
    const double x = std::min(1.0 - stop_short_m, 0.01 * k);
    s.p_W = r.p0_W + Eigen::Vector3d(x, 0, 0);
    const Eigen::Vector3d v(0.001 * k * k, 0, 0);  // second difference 0.002 every step
    if (controller == CommandSource::Snn) {
      s.snn_v_W = v;
      s.rate = k < 50 ? 0.5F : (k % 2 == 0 ? 0.1F : 0.3F);  // after warm-up: half in the band
      s.spikes = 100;
    } else {
      s.expert_v_W = v;
    }
    s.o = std::array<float, 6>{1, 0, 0, 0.1F, 0, 0};
    s.visible = k % 4 != 0;  // a quarter lost
    r.steps.push_back(s);
  }
  r.status.outcome = EpisodeOutcome::Completed;
  r.status.steps_completed = steps;
  r.status.final_p_W = r.steps.back().p_W;
  return r;
}

TEST(EvalMetrics, ScoresAnApproachErrorTimeJerkRateAndMarkerLoss) {
  const EvalConfig cfg;
  const RunMetrics m = compute_metrics(approach(CommandSource::Snn, 150, 0.05), kTarget, cfg);
  EXPECT_TRUE(m.success);
  EXPECT_NEAR(m.final_error_m, 0.05, 1e-12);
  EXPECT_NEAR(m.final_error_W.x(), -0.05, 1e-12);
  ASSERT_TRUE(m.time_to_radius_s);
  EXPECT_NEAR(*m.time_to_radius_s, 0.04 * 91, 1e-12) << "first step with error < 0.10 m is k = 91";
  EXPECT_NEAR(m.jerk_mean_mps, 0.002, 1e-12);
  EXPECT_NEAR(m.jerk_max_mps, 0.002, 1e-12);
  ASSERT_TRUE(m.rate_in_band_fraction);
  EXPECT_NEAR(*m.rate_in_band_fraction, 0.5, 1e-12);
  EXPECT_NEAR(m.marker_lost_fraction, 38.0 / 150, 1e-12);  // k = 0, 4, ..., 148
  ASSERT_TRUE(m.sops_per_step);
  EXPECT_DOUBLE_EQ(*m.sops_per_step, 300.0) << "3 readout synapses per spike";
  // 8576 MACs x 4.6 pJ + 300 x 0.9 pJ + 1024 x 9.2 pJ; the ANN: 8960 MACs x 4.6 pJ.
  EXPECT_NEAR(*m.snn_energy_nj_per_step, (8576 * 4.6 + 300 * 0.9 + 1024 * 9.2) * 1e-3, 1e-9);
  EXPECT_NEAR(m.ann_energy_nj_per_step, 8960 * 4.6e-3, 1e-9);
  EXPECT_EQ(m.missing_samples, 0U);
  EvalConfig leaky = cfg;
  leaky.network.leaky_stages = 2;
  EXPECT_NEAR(*compute_metrics(approach(CommandSource::Snn, 150, 0.05), kTarget, leaky).snn_energy_nj_per_step -
                  *m.snn_energy_nj_per_step,
              12 * 4.6e-3, 1e-9)
      << "two leaky output stages: 12 more MACs per step (2 per stage and axis)";
}

TEST(EvalMetrics, FailureIsAFinalErrorBeyondTheRadiusOrACrash) {
  const EvalConfig cfg;
  const RunMetrics far = compute_metrics(approach(CommandSource::Expert, 150, 0.2), kTarget, cfg);
  EXPECT_FALSE(far.success);
  EXPECT_FALSE(far.time_to_radius_s);
  EXPECT_FALSE(far.mean_rate) << "no telemetry for the expert";
  EvalRun crash = approach(CommandSource::Expert, 150, 0.0);
  crash.status.outcome = EpisodeOutcome::Crashed;
  const RunMetrics c = compute_metrics(crash, kTarget, cfg);
  EXPECT_TRUE(c.crashed);
  EXPECT_FALSE(c.success) << "close, but it crashed";
  // A step without the flying controller's command is counted, and breaks no jerk window.
  EvalRun gap = approach(CommandSource::Expert, 20, 0.5);
  gap.steps[10].expert_v_W.reset();
  EXPECT_EQ(compute_metrics(gap, kTarget, cfg).missing_samples, 1U);
}

TEST(EvalMetrics, StatisticsUseLinearInterpolationBetweenRanks) {
  const Stat s = stat_of({5, 1, 4, 2, 3});
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.median, 3.0);
  EXPECT_DOUBLE_EQ(s.p95, 4.8);
  EXPECT_EQ(stat_of({}).n, 0U);
}

TEST(EvalMetrics, TheSummaryAgreesWithEveryRunAndTabulatesBothControllers) {
  const EvalConfig cfg;
  std::vector<EvalRun> runs{approach(CommandSource::Expert, 150, 0.02), approach(CommandSource::Snn, 150, 0.05),
                            approach(CommandSource::Expert, 150, 0.03), approach(CommandSource::Snn, 150, 0.3)};
  std::vector<RunMetrics> metrics;
  for (const auto& r : runs) metrics.push_back(compute_metrics(r, kTarget, cfg));
  const auto s = summary_json(runs, metrics, cfg);
  EXPECT_DOUBLE_EQ(s["expert"]["success_rate"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(s["snn"]["success_rate"].get<double>(), 0.5);
  EXPECT_NEAR(s["snn"]["final_error_m"]["median"].get<double>(), 0.175, 1e-12);
  ASSERT_EQ(s["runs"].size(), 4U);
  for (const auto& r : s["runs"]) {
    EXPECT_EQ(r["success"].get<bool>(), r["final_error_m"].get<double>() < 0.10) << r.dump();
  }
  const std::string md = summary_markdown(s);
  EXPECT_THAT(md, HasSubstr("| success (final error < 0.1 m, no crash) | 100 % | 50 % |"));
  EXPECT_THAT(md, HasSubstr("| mean hidden spike rate | — |"));
  EXPECT_THAT(md, HasSubstr("nJ"));
}

// The verdicts of summary.json's "targets", by name.
std::map<std::string, bool> verdicts(const nlohmann::json& s) {
  std::map<std::string, bool> v;
  for (const auto& t : s["targets"]) v[t["target"].get<std::string>()] = t["met"].get<bool>();
  return v;
}

TEST(EvalMetrics, TrackingComparesTheMeanErrorCurvesFromStep300AndEachTargetIsJudged) {
  const EvalConfig cfg;
  auto summarise = [&](double snn_stop_short_m) {
    std::vector<EvalRun> runs{approach(CommandSource::Expert, 400, 0.02), approach(CommandSource::Snn, 400, snn_stop_short_m)};
    std::vector<RunMetrics> metrics;
    for (const auto& r : runs) metrics.push_back(compute_metrics(r, kTarget, cfg));
    return summary_json(runs, metrics, cfg);
  };
  const auto close = summarise(0.025);  // 1.25 x the expert's error after step 300
  EXPECT_TRUE(close["tracking"]["met"].get<bool>()) << close["tracking"].dump();
  EXPECT_NEAR(close["tracking"]["max_ratio"].get<double>(), 1.25, 1e-9);
  EXPECT_EQ(close["tracking"]["steps_compared"].get<int>(), 100);
  auto v = verdicts(close);
  EXPECT_TRUE(v.at("SNN success"));
  EXPECT_TRUE(v.at("expert success"));
  EXPECT_TRUE(v.at("median final |error| x")) << "2.5 cm <= 2 x 2 cm + 2 cm";
  EXPECT_TRUE(v.at("mean command jerk")) << "the same commands: 1 x the expert's";
  EXPECT_FALSE(v.at("steps with the spike rate in the band")) << "half the steps are out of the band";

  const auto lagging = summarise(0.07);  // 3.5 x, and beyond 2 x 2 cm + 2 cm
  EXPECT_FALSE(lagging["tracking"]["met"].get<bool>());
  EXPECT_NEAR(lagging["tracking"]["max_ratio"].get<double>(), 3.5, 1e-9);
  EXPECT_DOUBLE_EQ(lagging["tracking"]["steps_within_fraction"].get<double>(), 0.0);
  v = verdicts(lagging);
  EXPECT_FALSE(v.at("mean error curve from step 300"));
  EXPECT_FALSE(v.at("median final |error| x"));
  EXPECT_TRUE(v.at("median final |error| y")) << "no error off the x axis";
  const std::string md = summary_markdown(lagging);
  EXPECT_THAT(md, HasSubstr("| mean error curve from step 300 | <= 1.5 x expert's + 2 cm at every step | "
                            "worst 7 cm against 5 cm at step 300 (0 % of steps within); bare ratio: worst 3.50 x at "
                            "step 300 | **no** |"));
  EXPECT_THAT(md, HasSubstr("| quality target | required | reached | met |"));
  EXPECT_THAT(md, HasSubstr("| median final \\|error\\| x | <= 6 cm (2 x expert 2 cm + 2 cm) | 7 cm | **no** |"))
      << "a | inside a cell is escaped";
}

// An expert a few millimetres from p* makes a bare ratio judge millimetres: 1 cm against 4 mm is
// 2.5 x. The target adds the per-axis target's 2 cm slack, and keeps the bare ratio beside it.
TEST(EvalMetrics, TrackingNearAMillimetreExpertIsJudgedWithTheSlackAndTheBareRatioIsKept) {
  const EvalConfig cfg;
  std::vector<EvalRun> runs{approach(CommandSource::Expert, 400, 0.004), approach(CommandSource::Snn, 400, 0.01)};
  std::vector<RunMetrics> metrics;
  for (const auto& r : runs) metrics.push_back(compute_metrics(r, kTarget, cfg));
  const auto s = summary_json(runs, metrics, cfg);
  EXPECT_TRUE(s["tracking"]["met"].get<bool>()) << "1 cm <= 1.5 x 0.4 cm + 2 cm";
  EXPECT_NEAR(s["tracking"]["max_excess_m"].get<double>(), 0.01 - (1.5 * 0.004 + 0.02), 1e-9);
  EXPECT_FALSE(s["tracking"]["ratio_met"].get<bool>());
  EXPECT_NEAR(s["tracking"]["max_ratio"].get<double>(), 2.5, 1e-9);
  EXPECT_TRUE(verdicts(s).at("mean error curve from step 300"));
}

// The SNN's median time to first within 0.10 m against 1.2 x the expert's.
TEST(EvalMetrics, ArrivingLaterThanTheExpertBeyondTheRatioFailsTheTimeTarget) {
  const EvalConfig cfg;
  auto delayed = [](std::uint32_t delay_steps) {
    EvalRun r = approach(CommandSource::Snn, 400, 0.02);
    for (auto& st : r.steps) {
      const double x = st.step < delay_steps ? 0.0 : std::min(0.98, 0.01 * (st.step - delay_steps));
      st.p_W = r.p0_W + Eigen::Vector3d(x, 0, 0);
    }
    return r;
  };
  auto verdict = [&](std::uint32_t delay_steps) {
    std::vector<EvalRun> runs{approach(CommandSource::Expert, 400, 0.02), delayed(delay_steps)};
    std::vector<RunMetrics> metrics;
    for (const auto& r : runs) metrics.push_back(compute_metrics(r, kTarget, cfg));
    return verdicts(summary_json(runs, metrics, cfg)).at("median time to first within the radius");
  };
  // The expert arrives at step 91 (3.64 s): 1.2 x is 4.37 s, step 109.
  EXPECT_TRUE(verdict(0));
  EXPECT_TRUE(verdict(18)) << "step 109";
  EXPECT_FALSE(verdict(19)) << "step 110";
}

TEST(EvalMetrics, MeanErrorCurveDropsRunsThatEndedEarly) {
  const EvalConfig cfg;
  std::vector<EvalRun> runs{approach(CommandSource::Snn, 10, 0.5), approach(CommandSource::Snn, 5, 0.5),
                            approach(CommandSource::Expert, 3, 0.5)};
  std::vector<RunMetrics> metrics;
  for (const auto& r : runs) metrics.push_back(compute_metrics(r, kTarget, cfg));
  const auto curve = mean_error_curve(runs, metrics, CommandSource::Snn);
  ASSERT_EQ(curve.size(), 10U);
  EXPECT_DOUBLE_EQ(curve[4], metrics[0].error_m[4] / 2 + metrics[1].error_m[4] / 2);
  EXPECT_DOUBLE_EQ(curve[7], metrics[0].error_m[7]);
}

}  // namespace
}  // namespace spikeservo::evaluator
