// The hand-written BPTT against central finite differences, in double.
//
// The real forward pass uses the Heaviside step, whose derivative is zero almost everywhere: finite
// differences of it cannot see the surrogate gradient at all. So the check runs the same code with
// SpikeForward::Smooth, z = c + u / (1 + alpha |u|), whose exact derivative *is* the SuperSpike
// surrogate the backward pass uses. Every backward formula (readout, rate loss through z, the reset
// through z, the LIF recursion across internal and control steps, SiLU, LayerNorm, both Linear
// layers) is then checked exactly. Its only kink is at u = v_dec - v_th = 0 (in the second
// derivative): a difference that straddles it is detected by the sign pattern of u and retried
// with a smaller step (or skipped), and the all-parameter checks draw inputs that keep every u at
// least 1e-4 from it. Truncated gradients are the
// exact gradients of the forward pass with the boundary states pinned, which is what is checked.
// The readout gradient of the real, spiking network is checked directly (the readout does not feed
// back into the spikes).
#include "snn_test_support.hpp"
#include "spikeservo/snn/snn_bptt.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <limits>
#include <optional>
#include <utility>

namespace spikeservo::snn {
namespace {

using testing::random_obs;
using testing::random_targets;
using testing::small_model;
using Obs = SnnBptt<double>::ObsSeq;
using Cmd = SnnBptt<double>::CmdSeq;

struct Problem {
  SnnModelConfig model;
  SnnTrainingConfig training;
  Obs obs;
  Cmd targets;
  SnnParams<double> params;
  SpikeForward forward = SpikeForward::Smooth;
  double offset = 0.5;
};

Problem make_problem(const SnnModelConfig& m, int truncation, Eigen::Index steps, std::uint64_t seed,
                     SpikeForward f = SpikeForward::Smooth, double offset = 0.5) {
  Problem p{m, {}, {}, {}, SnnParams<double>::pytorch_default(m, seed), f, offset};
  p.training.truncation_steps = truncation;
  Rng rng(seed * 7919 + 1);
  p.obs = random_obs<double>(rng, steps);
  p.targets = random_targets<double>(rng, steps);
  // Stronger input currents than the default init, so spikes and resets happen within the episode.
  p.params.fc2_weight *= 4.0;
  p.params.fc2_bias *= 4.0;
  p.params.readout_weight *= 4.0;
  return p;
}

struct Eval {
  double loss;
  Eigen::Array<bool, Eigen::Dynamic, Eigen::Dynamic> above;  // sign pattern of v_dec - v_th
};

Eval evaluate(const Problem& pb, const SnnParams<double>& params, const std::vector<SnnState<double>>& pins,
              const std::optional<SnnState<double>>& primed_pin = std::nullopt) {
  SnnBptt<double> e(pb.model, pb.training);
  e.set_spike_forward(pb.forward, pb.offset);
  e.pin_boundary_states(pins);
  e.pin_primed_state(primed_pin);
  e.forward(params, pb.obs);
  return {e.loss(pb.targets).total, e.membrane_before_reset().array() > pb.model.v_th};
}

struct CheckStats {
  int checked = 0;
  int skipped = 0;  // entries whose every difference straddled the kink
  double max_rel = 0;
  std::string worst;
  // Entries the differences resolve to better than 1e-5 (gradient above 1e5 x rounding noise):
  // there the bound is 1e-4 with nothing added for noise.
  int resolved = 0;
  double max_rel_resolved = 0;
};

// Central differences refined by Richardson extrapolation: D(h) = (L(+h) - L(-h)) / 2h has error
// c h^2 + O(h^4), so (4 D(h/2) - D(h)) / 3 is O(h^4). h shrinks by 4x until two estimates agree to
// within the rounding noise of a difference (~eps L / h) plus 1e-6 relative. The smooth forward's
// features have width ~1/alpha in u, so a fixed step is either too coarse for them or too noisy
// for the smallest gradients (~1e-9: they pass through a = 0.01 and a surrogate of ~1e-3).
struct FdResult {
  double value = 0;
  double noise = 0;  // rounding noise of the accepted estimate
  bool ok = false;   // false: every step straddled a kink
};

template <class Eval>
FdResult richardson_derivative(double& theta, Eval&& eval_at, double loss_scale) {
  const double keep = theta;
  const auto diff = [&](double h, bool& clean) {
    theta = keep + h;
    const auto [up, up_clean] = eval_at();
    theta = keep - h;
    const auto [down, down_clean] = eval_at();
    theta = keep;
    clean = clean && up_clean && down_clean;
    return (up - down) / (2 * h);
  };
  constexpr double eps = std::numeric_limits<double>::epsilon();
  FdResult out;
  double prev = 0;
  bool have_prev = false;
  for (double h = 1e-3; h > 1e-9; h /= 4) {
    bool clean = true;
    const double d1 = diff(h, clean);
    const double d2 = diff(h / 2, clean);
    if (!clean) {
      have_prev = false;
      continue;
    }
    const double r = (4 * d2 - d1) / 3;
    const double noise = 10 * eps * loss_scale / h;
    out = {r, noise, true};
    if (have_prev && std::abs(r - prev) <= 1e-6 * std::abs(r) + noise) return out;
    prev = r;
    have_prev = true;
  }
  return out;
}

// Compares the analytic gradient with finite differences for `per_tensor` random entries of each
// tensor (0 = every entry). Records failures with gtest.
CheckStats check_gradient(const Problem& pb, bool pin, int per_tensor, std::uint64_t pick_seed, double tol = 1e-4) {
  SnnBptt<double> e(pb.model, pb.training);
  e.set_spike_forward(pb.forward, pb.offset);
  e.forward(pb.params, pb.obs);
  SnnParams<double> grad;
  const double loss = e.backward(pb.targets, grad).total;
  std::vector<SnnState<double>> pins;
  std::optional<SnnState<double>> primed_pin;
  if (pin) {
    pins.assign(e.boundary_states().begin(), e.boundary_states().end());
    if (pb.model.prime_steps > 0) primed_pin = e.primed_state();
  }
  const Eval base = evaluate(pb, pb.params, pins, primed_pin);
  EXPECT_EQ(base.loss, loss);

  CheckStats st;
  Rng pick(pick_seed);
  SnnParams<double> probe = pb.params;
  const auto eval_probe = [&] {
    const Eval ev = evaluate(pb, probe, pins, primed_pin);
    return std::pair<double, bool>{ev.loss, !(ev.above != base.above).any()};
  };
  SnnParams<double>::for_each(
      [&](std::string_view name, auto& theta, const auto& g) {
        std::vector<Eigen::Index> idx;
        if (per_tensor == 0 || per_tensor >= theta.size()) {
          for (Eigen::Index k = 0; k < theta.size(); ++k) idx.push_back(k);
        } else {
          for (int k = 0; k < per_tensor; ++k) idx.push_back(static_cast<Eigen::Index>(pick.uniform01() * static_cast<double>(theta.size())));
        }
        for (const Eigen::Index k : idx) {
          const FdResult fd = richardson_derivative(theta.data()[k], eval_probe, std::abs(loss));
          if (!fd.ok) {
            ++st.skipped;
            continue;
          }
          const double an = g.data()[k];
          const double err = std::abs(an - fd.value);
          const double rel = err / std::max({std::abs(an), std::abs(fd.value), 1e-300});
          ++st.checked;
          if (std::max(std::abs(an), std::abs(fd.value)) > 1e5 * fd.noise) {
            ++st.resolved;
            st.max_rel_resolved = std::max(st.max_rel_resolved, rel);
          }
          if (rel > st.max_rel) {
            st.max_rel = rel;
            st.worst = fmt::format("{}[{}]: analytic {} vs fd {} (noise {:.1e})", name, k, an, fd.value, fd.noise);
          }
          EXPECT_LE(err, tol * std::max(std::abs(an), std::abs(fd.value)) + fd.noise)
              << name << "[" << k << "]: analytic " << an << " vs finite difference " << fd.value;
        }
      },
      probe, grad);
  return st;
}

// Draws problems until one whose base point keeps every u at least `margin` from the kink.
Problem draw_clear_problem(const SnnModelConfig& m, int truncation, Eigen::Index steps, double offset, double margin) {
  for (std::uint64_t seed = 1; seed < 50; ++seed) {
    Problem pb = make_problem(m, truncation, steps, seed, SpikeForward::Smooth, offset);
    SnnBptt<double> e(pb.model, pb.training);
    e.set_spike_forward(pb.forward, pb.offset);
    e.forward(pb.params, pb.obs);
    if (e.min_threshold_margin() > margin) return pb;
  }
  ADD_FAILURE() << "no draw kept clear of the threshold";
  return make_problem(m, truncation, steps, 1);
}

// Every entry of every tensor checked, none skipped, and those the differences resolve within
// 1e-4; `label` heads the printed summary.
void expect_every_entry_exact(const CheckStats& st, const Problem& pb, const std::string& label) {
  EXPECT_EQ(st.skipped, 0);
  EXPECT_EQ(st.checked, static_cast<int>(pb.params.size()));
  std::printf("%s%d entries, max relative error %.2e (%s); %d resolved to 1e-5: max %.2e\n", label.c_str(), st.checked,
              st.max_rel, st.worst.c_str(), st.resolved, st.max_rel_resolved);
  EXPECT_LE(st.max_rel_resolved, 1e-4);
  EXPECT_GE(st.resolved, 20);
}

TEST(SnnGradient, EveryParameterMatchesFiniteDifferencesAcrossTheWholeEpisode) {
  // offset 0.5: rbar ~ 0.5 > 0.18, the upper rate penalty is active; offset 0: rbar ~ 0 < 0.05,
  // the lower one is.
  for (const double offset : {0.5, 0.0}) {
    const Problem pb = draw_clear_problem(small_model(), 0, 45, offset, 1e-4);
    expect_every_entry_exact(check_gradient(pb, false, 0, 1), pb, fmt::format("offset {:.1f}: ", offset));
  }
}

TEST(SnnGradient, TruncatedGradientIsExactForTheForwardPassWithDetachedBoundaryStates) {
  // 45 steps with truncation every 20: boundaries at t = 20 and 40, warm-up 13 steps.
  const Problem pb = draw_clear_problem(small_model(), 20, 45, 0.5, 1e-4);
  expect_every_entry_exact(check_gradient(pb, true, 0, 2), pb, "");
}

TEST(SnnGradient, LeakyOutputAndPerStepRatePenaltyMatchFiniteDifferencesAcrossCuts) {
  // The output integrator carries gradient from each command to all earlier ones up to the last
  // cut; the per-step rate penalty gives every step its own rate gradient. Both offsets put the
  // rates out of the band on opposite sides, so the penalty is active.
  SnnModelConfig m = small_model();
  m.output_decay = 0.8;
  for (const auto& [stages, offset] : {std::pair{1, 0.5}, std::pair{1, 0.0}, std::pair{2, 0.5}}) {
    m.output_stages = stages;
    Problem pb = draw_clear_problem(m, 20, 45, offset, 1e-4);
    pb.training.loss.rate_penalty = "step";
    pb.training.loss.rate_weight = 1.0;
    pb.training.loss.jerk_weight = 2.0;
    {
      SnnBptt<double> e(pb.model, pb.training);
      e.set_spike_forward(pb.forward, pb.offset);
      e.forward(pb.params, pb.obs);
      ASSERT_GT(e.loss(pb.targets).rate, 0.0) << "the rates must leave the band, or the rate gradient goes unchecked";
    }
    expect_every_entry_exact(check_gradient(pb, true, 0, 11), pb,
                             fmt::format("{} stage(s), offset {:.1f}: ", stages, offset));
  }
}

// A primed start (model.prime_steps) enters step 0 as a constant: with that state pinned, the
// gradient is exact for the forward pass, through three leaky stages and across the cuts.
TEST(SnnGradient, APrimedStartIsAConstantOfTheGraphAndTheRestIsExact) {
  SnnModelConfig m = small_model();
  m.output_decay = 0.75;
  m.output_stages = 3;
  m.prime_steps = 25;
  Problem pb = draw_clear_problem(m, 20, 45, 0.5, 1e-4);
  pb.training.loss.warmup_max_steps = 0;  // every step's command in the loss
  {
    SnnBptt<double> e(pb.model, pb.training);
    e.set_spike_forward(pb.forward, pb.offset);
    e.forward(pb.params, pb.obs);
    ASSERT_GT(e.primed_state().i.cwiseAbs().maxCoeff(), 0.0) << "priming must move the state off rest";
    ASSERT_GT(e.primed_state().output.cwiseAbs().maxCoeff(), 0.0) << "and the output stages";
  }
  expect_every_entry_exact(check_gradient(pb, true, 0, 5), pb, "");
}

// The command limit clips only the flown command (docs/snn.md, "Command limit"): the training pass
// fits the unclipped one, so with a limit far inside the readout's range the loss and every
// gradient are those of the model without it, bit for bit, and the finite-difference check of the
// leaky output above covers it.
TEST(SnnGradient, ACommandLimitLeavesTheTrainingLossAndGradientUnchanged) {
  SnnModelConfig m = small_model();
  m.output_decay = 0.8;
  m.v_max_mps = Eigen::Vector3d(0.5, 0.5, 0.35);
  Problem pb = draw_clear_problem(m, 20, 45, 0.5, 1e-4);
  SnnModelConfig limited = pb.model;
  limited.command_limit_mps = Eigen::Vector3d(0.01, 0.01, 0.01);
  SnnBptt<double> a(pb.model, pb.training), b(limited, pb.training);
  a.forward(pb.params, pb.obs);
  b.forward(pb.params, pb.obs);
  ASSERT_GT(a.commands().cwiseAbs().maxCoeff(), 0.01) << "the commands must reach beyond the limit";
  SnnParams<double> ga, gb;
  const auto la = a.backward(pb.targets, ga);
  const auto lb = b.backward(pb.targets, gb);
  EXPECT_EQ(la.total, lb.total);
  EXPECT_TRUE(ga == gb);
  EXPECT_EQ(a.commands(), b.commands());
}

TEST(SnnGradient, PaperSizedModelMatchesFiniteDifferencesOnSampledEntries) {
  const Problem pb = make_problem(SnnModelConfig{}, 20, 45, 3, SpikeForward::Smooth, 0.5);
  const CheckStats st = check_gradient(pb, true, 16, 3);
  EXPECT_GE(st.checked, 100);
  EXPECT_LE(st.skipped, 16) << "too many differences straddled the kink";
  std::printf("%d entries (%d skipped at the kink), max relative error %.2e (%s); %d resolved to 1e-5: max %.2e\n",
              st.checked, st.skipped, st.max_rel, st.worst.c_str(), st.resolved, st.max_rel_resolved);
  EXPECT_LE(st.max_rel_resolved, 1e-4);
}

TEST(SnnGradient, ReadoutGradientOfTheSpikingNetworkMatchesFiniteDifferences) {
  // The default model's leaky output carries state across the cuts at t = 20, 40: the truncated
  // gradient is exact for the forward pass with those boundary states pinned.
  Problem pb = make_problem(SnnModelConfig{}, 20, 45, 4, SpikeForward::Heaviside);
  ASSERT_GT(pb.model.output_decay, 0.0);
  SnnBptt<double> e(pb.model, pb.training);
  e.forward(pb.params, pb.obs);
  SnnParams<double> grad;
  e.backward(pb.targets, grad);
  ASSERT_GT(e.rates().sum(), 0.0);
  const std::vector<SnnState<double>> pins(e.boundary_states().begin(), e.boundary_states().end());
  ASSERT_EQ(pins.size(), 2U);
  constexpr double h = 1e-6;
  SnnParams<double> probe = pb.params;
  int checked = 0;
  for (auto* tensor : {&probe.readout_weight}) {
    for (Eigen::Index k = 0; k < tensor->size(); ++k) {
      const double keep = tensor->data()[k];
      tensor->data()[k] = keep + h;
      const double up = evaluate(pb, probe, pins).loss;
      tensor->data()[k] = keep - h;
      const double down = evaluate(pb, probe, pins).loss;
      tensor->data()[k] = keep;
      const double fd = (up - down) / (2 * h), an = grad.readout_weight.data()[k];
      ASSERT_LE(std::abs(an - fd), 1e-4 * std::max(std::abs(an), std::abs(fd)) + 1e-10) << "readout.weight[" << k << "]";
      ++checked;
    }
  }
  for (Eigen::Index k = 0; k < 3; ++k) {
    probe.readout_bias[k] += h;
    const double up = evaluate(pb, probe, pins).loss;
    probe.readout_bias[k] -= 2 * h;
    const double down = evaluate(pb, probe, pins).loss;
    probe.readout_bias[k] += h;
    const double fd = (up - down) / (2 * h);
    EXPECT_NEAR(grad.readout_bias[k], fd, 1e-4 * std::abs(fd) + 1e-10);
  }
  EXPECT_EQ(checked, 3 * 128);
}

TEST(SnnGradient, FloatGradientAgreesWithDoubleWhenTheSpikesAgree) {
  const Problem pb = make_problem(SnnModelConfig{}, 20, 120, 5, SpikeForward::Heaviside);
  SnnBptt<double> ed(pb.model, pb.training);
  ed.forward(pb.params, pb.obs);
  SnnParams<double> gd;
  const auto ld = ed.backward(pb.targets, gd);
  SnnBptt<float> ef(pb.model, pb.training);
  const SnnParams<float> pf = pb.params.cast<float>();
  ef.forward(pf, pb.obs.cast<float>());
  SnnParams<float> gf;
  const auto lf = ef.backward(pb.targets.cast<float>(), gf);
  ASSERT_EQ((ed.membrane_before_reset().array() > 0.3).count(),
            (ef.membrane_before_reset().array() > 0.3F).count());
  EXPECT_NEAR(lf.total, ld.total, 1e-5 * ld.total);
  SnnParams<double>::for_each(
      [&](std::string_view name, const auto& a, const auto& b) {
        const double rel = (a - b.template cast<double>()).norm() / a.norm();
        EXPECT_LT(rel, 1e-3) << name;
      },
      gd, gf);
}

TEST(SnnTruncation, CutsTheGradientButNotTheState) {
  SnnModelConfig memoryless;
  memoryless.output_decay = 0.0;  // the readout gradient then needs only rbar (a leaky output carries across cuts)
  const Problem cut = make_problem(memoryless, 20, 90, 6, SpikeForward::Heaviside);
  Problem full = cut;
  full.training.truncation_steps = 0;
  SnnBptt<double> a(cut.model, cut.training), b(full.model, full.training);
  a.forward(cut.params, cut.obs);
  b.forward(full.params, full.obs);
  EXPECT_EQ(a.commands(), b.commands());
  EXPECT_EQ(a.rates(), b.rates());
  EXPECT_EQ(a.state().v, b.state().v);
  SnnParams<double> ga, gb;
  const auto la = a.backward(cut.targets, ga);
  const auto lb = b.backward(full.targets, gb);
  EXPECT_EQ(la.total, lb.total);
  EXPECT_GT((ga.fc2_weight - gb.fc2_weight).norm(), 1e-3 * gb.fc2_weight.norm());
  EXPECT_GT((ga.fc1_weight - gb.fc1_weight).norm(), 1e-3 * gb.fc1_weight.norm());
  // The readout gradient needs only rbar, which the cut does not touch.
  EXPECT_EQ(ga.readout_weight, gb.readout_weight);
  EXPECT_EQ(a.boundary_states().size(), 4U);  // t = 20, 40, 60, 80
}

TEST(SnnTruncation, LateLossesSendNoGradientToInputsBeforeTheCut) {
  // Only behavioural cloning from t = 20 on: warm-up = min(20, floor(0.99 * 45)) = 20.
  Problem pb = make_problem(SnnModelConfig{}, 20, 45, 7, SpikeForward::Heaviside);
  pb.training.loss.warmup_max_steps = 20;
  pb.training.loss.warmup_fraction = 0.99;
  pb.training.loss.jerk_weight = 0;
  pb.training.loss.rate_weight = 0;
  for (const int trunc : {20, 0}) {
    pb.training.truncation_steps = trunc;
    SnnBptt<double> e(pb.model, pb.training);
    e.forward(pb.params, pb.obs);
    SnnParams<double> g;
    const auto L = e.backward(pb.targets, g);
    ASSERT_EQ(L.warmup_steps, 20U);
    const auto gx = e.input_current_gradient();
    const double before = gx.leftCols(20).cwiseAbs().maxCoeff();
    const double after = gx.rightCols(25).cwiseAbs().maxCoeff();
    EXPECT_GT(after, 0.0);
    if (trunc == 20) {
      EXPECT_EQ(before, 0.0) << "gradient crossed the cut at t = 20";
    } else {
      EXPECT_GT(before, 1e-6 * after) << "without truncation the early inputs matter";
    }
  }
}

TEST(SnnGradient, ANewEpisodeStartsFromAFreshStateAndAFreshTape) {
  const Problem pa = make_problem(SnnModelConfig{}, 20, 70, 8, SpikeForward::Heaviside);
  const Problem pb = make_problem(SnnModelConfig{}, 20, 50, 9, SpikeForward::Heaviside);
  SnnBptt<double> reused(pa.model, pa.training), fresh(pa.model, pa.training);
  SnnParams<double> g1, g2;
  reused.forward(pa.params, pa.obs);
  reused.backward(pa.targets, g1);
  reused.forward(pa.params, pb.obs);
  const auto l1 = reused.backward(pb.targets, g1);
  fresh.forward(pa.params, pb.obs);
  const auto l2 = fresh.backward(pb.targets, g2);
  EXPECT_EQ(l1.total, l2.total);
  EXPECT_TRUE(g1 == g2);
}

TEST(SnnLoss, TermsFollowTheirDefinitions) {
  const Problem pb = make_problem(SnnModelConfig{}, 20, 40, 10, SpikeForward::Heaviside);
  SnnBptt<double> e(pb.model, pb.training);
  e.forward(pb.params, pb.obs);
  const auto L = e.loss(pb.targets);
  const auto c = e.commands();
  // By the definitions (paper eq. 9-12), written out independently.
  const std::size_t nw = 12;  // min(50, floor(0.3 * 40))
  ASSERT_EQ(L.warmup_steps, nw);
  const double w[3] = {1, 6, 3};
  double bc = 0, jerk = 0, rsum = 0;
  for (Eigen::Index t = 12; t < 40; ++t) {
    for (int j = 0; j < 3; ++j) bc += w[j] * std::pow(c(j, t) - pb.targets(j, t), 2);
    rsum += e.rates().col(t).sum();
  }
  bc /= 3.0 * 28.0;
  for (Eigen::Index t = 2; t < 40; ++t) jerk += (c.col(t) - 2 * c.col(t - 1) + c.col(t - 2)).squaredNorm();
  jerk /= 38.0;
  const double rbar = rsum / (28.0 * 128.0);
  const double rate = std::pow(std::max(0.0, 0.05 - rbar), 2) + std::pow(std::max(0.0, rbar - 0.18), 2);
  EXPECT_NEAR(L.bc, bc, 1e-14);
  EXPECT_NEAR(L.jerk, jerk, 1e-14);
  EXPECT_NEAR(L.rbar, rbar, 1e-14);
  EXPECT_NEAR(L.rate, rate, 1e-14);
  EXPECT_NEAR(L.total, bc + 0.02 * jerk + 0.01 * rate, 1e-14);
  EXPECT_GT(L.jerk, 0.0);
}

TEST(SnnLoss, PerStepRatePenaltyAveragesEachStepsBandViolation) {
  Problem pb = make_problem(SnnModelConfig{}, 20, 40, 10, SpikeForward::Heaviside);
  pb.training.loss.rate_penalty = "step";
  SnnBptt<double> e(pb.model, pb.training);
  e.forward(pb.params, pb.obs);
  const auto L = e.loss(pb.targets);
  double rate = 0;
  for (Eigen::Index t = 12; t < 40; ++t) {
    const double r = e.rates().col(t).mean();
    rate += std::pow(std::max(0.0, 0.05 - r), 2) + std::pow(std::max(0.0, r - 0.18), 2);
  }
  rate /= 28.0;
  EXPECT_NEAR(L.rate, rate, 1e-14);
  EXPECT_GT(L.rate, 0.0);
  // By Jensen, the mean of per-step penalties is at least the penalty of the mean rate.
  pb.training.loss.rate_penalty = "episode";
  SnnBptt<double> ep(pb.model, pb.training);
  ep.forward(pb.params, pb.obs);
  EXPECT_GE(L.rate, ep.loss(pb.targets).rate);
}

TEST(SnnLoss, WarmupIsMinOf50AndThirtyPercent) {
  const SnnLossConfig lc;
  EXPECT_EQ(warmup_steps(lc, 1), 0U);
  EXPECT_EQ(warmup_steps(lc, 10), 3U);
  EXPECT_EQ(warmup_steps(lc, 100), 30U);
  EXPECT_EQ(warmup_steps(lc, 166), 49U);
  EXPECT_EQ(warmup_steps(lc, 600), 50U);
}

TEST(SnnLoss, EpisodesShorterThanThreeStepsHaveNoJerkAndMismatchedTargetsAreRejected) {
  const Problem pb = make_problem(SnnModelConfig{}, 20, 2, 11, SpikeForward::Heaviside);
  SnnBptt<double> e(pb.model, pb.training);
  e.forward(pb.params, pb.obs);
  SnnParams<double> g;
  const auto L = e.backward(pb.targets, g);
  EXPECT_EQ(L.jerk, 0.0);
  EXPECT_TRUE(std::isfinite(L.total));
  EXPECT_TRUE(g.all_finite());
  EXPECT_THROW((void)e.loss(pb.targets.leftCols(1)), std::invalid_argument);
}

}  // namespace
}  // namespace spikeservo::snn
