#include "spikeservo/evaluator/eval_metrics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string_view>

namespace spikeservo::evaluator {

namespace {

const std::optional<Eigen::Vector3d>& flying_command(const EvalStep& s, CommandSource controller) {
  return controller == CommandSource::Snn ? s.snn_v_W : s.expert_v_W;
}

nlohmann::json opt(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }

// Text for a markdown table cell: a '|' in it (|error|) would end the cell.
std::string md_cell(std::string_view text) {
  std::string out;
  for (const char ch : text) {
    if (ch == '|') out += '\\';
    out += ch;
  }
  return out;
}

nlohmann::json stat_json(const Stat& s) { return {{"mean", s.mean}, {"median", s.median}, {"p95", s.p95}, {"n", s.n}}; }

}  // namespace

RunMetrics compute_metrics(const EvalRun& run, const Eigen::Vector3d& target_W, const EvalConfig& cfg) {
  RunMetrics m;
  m.outcome = std::string(to_string(run.status.outcome));
  m.crashed = run.status.outcome == EpisodeOutcome::Crashed;
  m.final_error_W = run.status.final_p_W - target_W;
  m.final_error_m = m.final_error_W.norm();
  // Flew all its steps (no crash, no exit, no lost source) and ended inside the radius.
  m.success = run.status.outcome == EpisodeOutcome::Completed && m.final_error_m < cfg.success_radius_m;

  double jerk_sum = 0;
  std::size_t jerk_n = 0, visible = 0, with_features = 0, in_band = 0, band_n = 0, rate_n = 0;
  double rate_sum = 0, spikes_sum = 0;
  m.error_m.reserve(run.steps.size());
  for (std::size_t k = 0; k < run.steps.size(); ++k) {
    const EvalStep& s = run.steps[k];
    const double e = (s.p_W - target_W).norm();
    m.error_m.push_back(e);
    if (!m.time_to_radius_s && e < cfg.success_radius_m) m.time_to_radius_s = s.t_s;
    if (!flying_command(s, run.controller) || !s.o) ++m.missing_samples;
    if (s.o) {
      ++with_features;
      visible += s.visible ? 1 : 0;
    }
    if (k >= 2) {
      const auto& a = flying_command(run.steps[k], run.controller);
      const auto& b = flying_command(run.steps[k - 1], run.controller);
      const auto& c = flying_command(run.steps[k - 2], run.controller);
      if (a && b && c) {
        const double j = (*a - 2.0 * *b + *c).norm();
        jerk_sum += j;
        m.jerk_max_mps = std::max(m.jerk_max_mps, j);
        ++jerk_n;
      }
    }
    if (s.rate && run.controller == CommandSource::Snn) {  // snn_inference answers every run; only its own count
      rate_sum += *s.rate;
      spikes_sum += s.spikes;
      ++rate_n;
      if (s.step >= cfg.rate_warmup_steps) {
        ++band_n;
        in_band += (*s.rate >= cfg.rate_low && *s.rate <= cfg.rate_high) ? 1 : 0;
      }
    }
  }
  m.jerk_mean_mps = jerk_n > 0 ? jerk_sum / static_cast<double>(jerk_n) : 0.0;
  m.marker_lost_fraction = with_features > 0 ? 1.0 - static_cast<double>(visible) / with_features : 1.0;

  const NetworkSize& n = cfg.network;
  const double dense_macs = n.obs * n.proj_hidden + n.proj_hidden * n.neurons;  // fc1 + fc2, once per step
  const double ann_macs = dense_macs + n.neurons * n.cmd;
  m.ann_energy_nj_per_step = ann_macs * cfg.energy.mac_pj * 1e-3;
  if (rate_n > 0) {
    m.mean_rate = rate_sum / static_cast<double>(rate_n);
    if (band_n > 0) m.rate_in_band_fraction = static_cast<double>(in_band) / static_cast<double>(band_n);
    const double spikes = spikes_sum / static_cast<double>(rate_n);
    m.sops_per_step = spikes * n.cmd;
    const double lif = static_cast<double>(n.neurons) * n.internal_steps;
    const double snn_macs = dense_macs + 2.0 * n.leaky_stages * n.cmd;  // d y + (1 - d) x: 2 multiply-adds
    m.snn_energy_nj_per_step =
        (snn_macs * cfg.energy.mac_pj + *m.sops_per_step * cfg.energy.accumulate_pj + lif * cfg.energy.lif_update_pj) *
        1e-3;
  }
  return m;
}

Stat stat_of(std::vector<double> v) {
  Stat s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  const auto quantile = [&](double q) {
    // Linear interpolation between closest ranks (numpy's default).
    const double pos = q * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, v.size() - 1);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
  };
  s.median = quantile(0.5);
  s.p95 = quantile(0.95);
  return s;
}

std::vector<double> mean_error_curve(const std::vector<EvalRun>& runs, const std::vector<RunMetrics>& metrics,
                                     CommandSource controller) {
  std::vector<double> sum;
  std::vector<std::size_t> count;
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].controller != controller) continue;
    const auto& e = metrics[i].error_m;
    if (e.size() > sum.size()) {
      sum.resize(e.size(), 0.0);
      count.resize(e.size(), 0);
    }
    for (std::size_t k = 0; k < e.size(); ++k) {
      sum[k] += e[k];
      ++count[k];
    }
  }
  for (std::size_t k = 0; k < sum.size(); ++k) sum[k] /= static_cast<double>(count[k]);
  return sum;
}

namespace {

// SNN against expert mean error curves from `from_step` on. Judged: snn(k) <= ratio x expert(k) +
// slack at every step (the worst excess over that bound and where). Reported beside it, the bare
// ratio snn(k) / expert(k) of the earlier definition (expert floored at 1 mm).
nlohmann::json tracking_json(const std::vector<double>& expert, const std::vector<double>& snn, const QualityTargets& q) {
  const std::size_t from = q.tracking_from_step, end = std::min(expert.size(), snn.size());
  nlohmann::json t{{"from_step", from}, {"ratio_target", q.tracking_ratio}, {"slack_m", q.tracking_slack_m}};
  if (end <= from) {
    t["steps_compared"] = 0;
    t["met"] = false;
    t["ratio_met"] = false;
    return t;
  }
  double worst_ratio = 0, worst_excess = -1e300;
  std::size_t worst_ratio_k = from, worst_excess_k = from, within = 0, ratio_within = 0;
  for (std::size_t k = from; k < end; ++k) {
    const double bound = q.tracking_ratio * expert[k] + q.tracking_slack_m;
    within += snn[k] <= bound ? 1 : 0;
    if (snn[k] - bound > worst_excess) worst_excess = snn[k] - bound, worst_excess_k = k;
    const double r = snn[k] / std::max(expert[k], 1e-3);
    ratio_within += r <= q.tracking_ratio ? 1 : 0;
    if (r > worst_ratio) worst_ratio = r, worst_ratio_k = k;
  }
  const double n = static_cast<double>(end - from);
  t["steps_compared"] = end - from;
  t["max_excess_m"] = worst_excess;  // <= 0: within the bound everywhere
  t["max_excess_step"] = worst_excess_k;
  t["snn_mean_error_m_at_max_excess"] = snn[worst_excess_k];
  t["bound_m_at_max_excess"] = q.tracking_ratio * expert[worst_excess_k] + q.tracking_slack_m;
  t["steps_within_fraction"] = static_cast<double>(within) / n;
  t["met"] = within == end - from;
  t["max_ratio"] = worst_ratio;
  t["max_ratio_step"] = worst_ratio_k;
  t["ratio_steps_within_fraction"] = static_cast<double>(ratio_within) / n;
  t["ratio_met"] = ratio_within == end - from;
  t["snn_mean_error_m_at_from"] = snn[from];
  t["expert_mean_error_m_at_from"] = expert[from];
  return t;
}

nlohmann::json target_json(std::string name, std::string required, std::string reached, bool met) {
  return {{"target", std::move(name)}, {"required", std::move(required)}, {"reached", std::move(reached)}, {"met", met}};
}

// The quality targets, each judged from the aggregates.
nlohmann::json targets_json(const nlohmann::json& ex, const nlohmann::json& sn, const nlohmann::json& tracking,
                            const QualityTargets& q) {
  nlohmann::json out = nlohmann::json::array();
  const double s_snn = sn["success_rate"].get<double>(), s_ex = ex["success_rate"].get<double>();
  out.push_back(target_json("SNN success", fmt::format(">= {:.0f} %", 100 * q.min_snn_success),
                            fmt::format("{:.0f} %", 100 * s_snn), s_snn >= q.min_snn_success));
  out.push_back(target_json("expert success", fmt::format(">= {:.0f} %", 100 * q.min_expert_success),
                            fmt::format("{:.0f} %", 100 * s_ex), s_ex >= q.min_expert_success));
  for (const char* axis : {"x", "y", "z"}) {
    const double e = ex["final_error_abs_m"][axis]["median"].get<double>();
    const double s = sn["final_error_abs_m"][axis]["median"].get<double>();
    const double bound = q.axis_error_ratio * e + q.axis_error_slack_m;
    out.push_back(target_json(fmt::format("median final |error| {}", axis),
                              fmt::format("<= {:.3g} cm ({:g} x expert {:.3g} cm + {:g} cm)", 100 * bound,
                                          q.axis_error_ratio, 100 * e, 100 * q.axis_error_slack_m),
                              fmt::format("{:.3g} cm", 100 * s), s <= bound));
  }
  out.push_back(target_json(
      fmt::format("mean error curve from step {}", q.tracking_from_step),
      fmt::format("<= {:g} x expert's + {:g} cm at every step", q.tracking_ratio, 100 * q.tracking_slack_m),
      tracking.value("steps_compared", 0) > 0
          ? fmt::format("worst {:.3g} cm against {:.3g} cm at step {} ({:.0f} % of steps within); bare ratio: worst "
                        "{:.2f} x at step {}",
                        100 * tracking["snn_mean_error_m_at_max_excess"].get<double>(),
                        100 * tracking["bound_m_at_max_excess"].get<double>(),
                        tracking["max_excess_step"].get<std::size_t>(),
                        100 * tracking["steps_within_fraction"].get<double>(), tracking["max_ratio"].get<double>(),
                        tracking["max_ratio_step"].get<std::size_t>())
          : std::string("no step to compare"),
      tracking["met"].get<bool>()));
  const auto& t_ex = ex["time_to_radius_s"];
  const auto& t_sn = sn["time_to_radius_s"];
  const bool both_reach = t_ex["n"].get<int>() > 0 && t_sn["n"].get<int>() > 0;
  out.push_back(target_json(
      "median time to first within the radius",
      both_reach ? fmt::format("<= {:.3g} s ({:g} x expert {:.3g} s)", q.time_to_radius_ratio * t_ex["median"].get<double>(),
                               q.time_to_radius_ratio, t_ex["median"].get<double>())
                 : fmt::format("<= {:g} x expert's", q.time_to_radius_ratio),
      t_sn["n"].get<int>() > 0 ? fmt::format("{:.3g} s", t_sn["median"].get<double>()) : std::string("never"),
      both_reach && t_sn["median"].get<double>() <= q.time_to_radius_ratio * t_ex["median"].get<double>()));
  const double band = sn.contains("rate_in_band_fraction") ? sn["rate_in_band_fraction"]["mean"].get<double>() : 0.0;
  out.push_back(target_json("steps with the spike rate in the band", fmt::format(">= {:.0f} %", 100 * q.min_rate_in_band),
                            fmt::format("{:.1f} %", 100 * band), band >= q.min_rate_in_band));
  const double j_ex = ex["jerk_mean_mps"]["mean"].get<double>(), j_sn = sn["jerk_mean_mps"]["mean"].get<double>();
  out.push_back(target_json("mean command jerk",
                            fmt::format("<= {:.3g} m/s ({:g} x expert {:.3g})", q.jerk_ratio * j_ex, q.jerk_ratio, j_ex),
                            fmt::format("{:.3g} m/s ({:.1f} x expert)", j_sn, j_sn / std::max(j_ex, 1e-12)),
                            j_sn <= q.jerk_ratio * j_ex));
  return out;
}

}  // namespace

nlohmann::json summary_json(const std::vector<EvalRun>& runs, const std::vector<RunMetrics>& metrics,
                            const EvalConfig& cfg) {
  nlohmann::json out;
  out["success_radius_m"] = cfg.success_radius_m;
  out["rate_band"] = {cfg.rate_low, cfg.rate_high};
  out["energy_pj"] = {{"mac", cfg.energy.mac_pj}, {"accumulate", cfg.energy.accumulate_pj},
                      {"lif_update", cfg.energy.lif_update_pj}, {"source", "Horowitz, ISSCC 2014, 45 nm"}};
  nlohmann::json per_run = nlohmann::json::array();
  for (CommandSource c : {CommandSource::Expert, CommandSource::Snn}) {
    std::vector<double> final_err, ex, ey, ez, jerk_mean, jerk_max, ttr, rate, band, lost, energy;
    std::size_t n = 0, ok = 0, crashed = 0;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      if (runs[i].controller != c) continue;
      const RunMetrics& m = metrics[i];
      ++n;
      ok += m.success ? 1 : 0;
      crashed += m.crashed ? 1 : 0;
      final_err.push_back(m.final_error_m);
      ex.push_back(std::abs(m.final_error_W.x()));
      ey.push_back(std::abs(m.final_error_W.y()));
      ez.push_back(std::abs(m.final_error_W.z()));
      jerk_mean.push_back(m.jerk_mean_mps);
      jerk_max.push_back(m.jerk_max_mps);
      if (m.time_to_radius_s) ttr.push_back(*m.time_to_radius_s);
      if (m.mean_rate) rate.push_back(*m.mean_rate);
      if (m.rate_in_band_fraction) band.push_back(*m.rate_in_band_fraction);
      if (m.snn_energy_nj_per_step) energy.push_back(*m.snn_energy_nj_per_step);
      lost.push_back(m.marker_lost_fraction);
    }
    if (n == 0) continue;
    nlohmann::json a;
    a["runs"] = n;
    a["success_rate"] = static_cast<double>(ok) / static_cast<double>(n);
    a["crashes"] = crashed;
    a["final_error_m"] = stat_json(stat_of(final_err));
    a["final_error_abs_m"] = {{"x", stat_json(stat_of(ex))}, {"y", stat_json(stat_of(ey))}, {"z", stat_json(stat_of(ez))}};
    a["time_to_radius_s"] = stat_json(stat_of(ttr));
    a["jerk_mean_mps"] = stat_json(stat_of(jerk_mean));
    a["jerk_max_mps"] = stat_json(stat_of(jerk_max));
    a["marker_lost_fraction"] = stat_json(stat_of(lost));
    if (!rate.empty()) {
      a["mean_rate"] = stat_json(stat_of(rate));
      a["rate_in_band_fraction"] = stat_json(stat_of(band));
      a["snn_energy_nj_per_step"] = stat_json(stat_of(energy));
    }
    a["ann_energy_nj_per_step"] = metrics.empty() ? 0.0 : metrics.front().ann_energy_nj_per_step;
    out[std::string(to_string(c))] = a;
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const EvalRun& r = runs[i];
    const RunMetrics& m = metrics[i];
    per_run.push_back({{"pose", r.pose_index},
                       {"seed", r.seed},
                       {"controller", std::string(to_string(r.controller))},
                       {"p0", {r.p0_W.x(), r.p0_W.y(), r.p0_W.z()}},
                       {"outcome", m.outcome},
                       {"steps", r.status.steps_completed},
                       {"success", m.success},
                       {"final_error_m", m.final_error_m},
                       {"final_error", {m.final_error_W.x(), m.final_error_W.y(), m.final_error_W.z()}},
                       {"time_to_radius_s", opt(m.time_to_radius_s)},
                       {"jerk_mean_mps", m.jerk_mean_mps},
                       {"jerk_max_mps", m.jerk_max_mps},
                       {"mean_rate", opt(m.mean_rate)},
                       {"rate_in_band_fraction", opt(m.rate_in_band_fraction)},
                       {"marker_lost_fraction", m.marker_lost_fraction},
                       {"sops_per_step", opt(m.sops_per_step)},
                       {"snn_energy_nj_per_step", opt(m.snn_energy_nj_per_step)},
                       {"missing_samples", m.missing_samples}});
  }
  out["runs"] = per_run;
  if (out.contains("expert") && out.contains("snn")) {
    const auto ex = mean_error_curve(runs, metrics, CommandSource::Expert);
    const auto sn = mean_error_curve(runs, metrics, CommandSource::Snn);
    out["tracking"] = tracking_json(ex, sn, cfg.targets);
    out["targets"] = targets_json(out["expert"], out["snn"], out["tracking"], cfg.targets);
  }
  return out;
}

std::string summary_markdown(const nlohmann::json& s) {
  auto cell = [&](const char* c, const std::function<std::string(const nlohmann::json&)>& f) {
    return s.contains(c) ? f(s[c]) : std::string("—");
  };
  auto stat = [](const nlohmann::json& j, double scale, const char* unit) {
    return fmt::format("{:.3g} / {:.3g} / {:.3g} {}", scale * j["mean"].get<double>(), scale * j["median"].get<double>(),
                       scale * j["p95"].get<double>(), unit);
  };
  std::string md = "| metric (mean / median / p95) | expert | snn |\n|---|---|---|\n";
  auto row = [&](const std::string& name, const std::function<std::string(const nlohmann::json&)>& f) {
    md += fmt::format("| {} | {} | {} |\n", md_cell(name), cell("expert", f), cell("snn", f));
  };
  row("runs", [](const nlohmann::json& j) { return std::to_string(j["runs"].get<int>()); });
  row(fmt::format("success (final error < {} m, no crash)", s["success_radius_m"].get<double>()),
      [](const nlohmann::json& j) { return fmt::format("{:.0f} %", 100 * j["success_rate"].get<double>()); });
  row("crashes", [](const nlohmann::json& j) { return std::to_string(j["crashes"].get<int>()); });
  row("final error", [&](const nlohmann::json& j) { return stat(j["final_error_m"], 100, "cm"); });
  for (const char* axis : {"x", "y", "z"}) {
    row(fmt::format("final |error| {}", axis),
        [&](const nlohmann::json& j) { return stat(j["final_error_abs_m"][axis], 100, "cm"); });
  }
  row("time to first within the radius", [&](const nlohmann::json& j) {
    return j["time_to_radius_s"]["n"].get<int>() > 0 ? stat(j["time_to_radius_s"], 1, "s") : std::string("never");
  });
  row("command jerk, mean", [&](const nlohmann::json& j) { return stat(j["jerk_mean_mps"], 1, "m/s"); });
  row("command jerk, max", [&](const nlohmann::json& j) { return stat(j["jerk_max_mps"], 1, "m/s"); });
  row("marker lost", [&](const nlohmann::json& j) { return stat(j["marker_lost_fraction"], 100, "%"); });
  row("mean hidden spike rate", [&](const nlohmann::json& j) {
    return j.contains("mean_rate") ? stat(j["mean_rate"], 1, "") : std::string("—");
  });
  row("steps with the rate in the band", [&](const nlohmann::json& j) {
    return j.contains("rate_in_band_fraction") ? stat(j["rate_in_band_fraction"], 100, "%") : std::string("—");
  });
  row("energy per control step (SNN vs dense ANN)", [&](const nlohmann::json& j) {
    return j.contains("snn_energy_nj_per_step")
               ? fmt::format("{:.1f} vs {:.1f} nJ", j["snn_energy_nj_per_step"]["mean"].get<double>(),
                             j["ann_energy_nj_per_step"].get<double>())
               : std::string("—");
  });
  if (s.contains("targets")) {
    md += "\n| quality target | required | reached | met |\n|---|---|---|---|\n";
    const auto cell_text = [](const nlohmann::json& j) { return md_cell(j.get<std::string>()); };
    for (const auto& t : s["targets"]) {
      md += fmt::format("| {} | {} | {} | {} |\n", cell_text(t["target"]), cell_text(t["required"]),
                        cell_text(t["reached"]), t["met"].get<bool>() ? "yes" : "**no**");
    }
  }
  return md;
}

}  // namespace spikeservo::evaluator
