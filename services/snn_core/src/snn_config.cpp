#include "spikeservo/snn/snn_config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace spikeservo::snn {

void SnnModelConfig::validate(const config::Checker& at) const {
  // Upper bounds only keep a typo from allocating gigabytes; the paper's sizes are far inside.
  at.in_range("proj_hidden", proj_hidden, 1, 4096);
  at.in_range("neurons", neurons, 1, 65536);
  at.in_range("layer_norm_eps", layer_norm_eps, 1e-12, 1.0);
  at.in_range("internal_steps", internal_steps, 1, 1024);
  at.positive("dt_s", dt_s);
  at.non_negative("tau_mem_inv_per_s", tau_mem_inv_per_s);
  at.non_negative("tau_syn_inv_per_s", tau_syn_inv_per_s);
  // a = dt / tau_mem and b = dt / tau_syn are forward-Euler factors: beyond 1 the decay overshoots.
  at.require(dt_s * tau_mem_inv_per_s <= 1.0, "tau_mem_inv_per_s", "dt_s * tau_mem_inv_per_s must be <= 1");
  at.require(dt_s * tau_syn_inv_per_s <= 1.0, "tau_syn_inv_per_s", "dt_s * tau_syn_inv_per_s must be <= 1");
  at.require(std::isfinite(v_th), "v_th", "must be finite");
  at.require(std::isfinite(v_leak), "v_leak", "must be finite");
  at.require(std::isfinite(v_reset), "v_reset", "must be finite");
  at.require(v_reset < v_th, "v_reset", "must be below v_th");
  at.positive("surrogate_alpha", surrogate_alpha);
  at.all_positive("v_max_mps", v_max_mps);
  at.in_range("output_decay", output_decay, 0.0, 0.999);
  at.in_range("output_stages", output_stages, 1, kMaxOutputStages);
  at.all_non_negative("command_limit_mps", command_limit_mps);
  at.require(command_limit_mps.allFinite(), "command_limit_mps", "must be finite (0: no clip)");
  at.require(v_max_mps.allFinite(), "v_max_mps", "must be finite");
  at.in_range("prime_steps", prime_steps, 0, kMaxPrimeSteps);
}

void SnnLossConfig::validate(const config::Checker& at) const {
  at.in_range("warmup_max_steps", warmup_max_steps, 0, 1'000'000);
  at.in_range("warmup_fraction", warmup_fraction, 0.0, 0.99);
  at.all_non_negative("bc_axis_weights", bc_axis_weights);
  at.in_range("rate_low", rate_low, 0.0, 1.0);
  at.in_range("rate_high", rate_high, 0.0, 1.0);
  at.require(rate_low <= rate_high, "rate_high", fmt::format("must be >= rate_low ({})", rate_low));
  at.require(rate_penalty == "episode" || rate_penalty == "step", "rate_penalty",
             fmt::format("must be episode or step, not '{}'", rate_penalty));
  at.non_negative("bc_weight", bc_weight);
  at.non_negative("jerk_weight", jerk_weight);
  at.non_negative("rate_weight", rate_weight);
}

void AdamConfig::validate(const config::Checker& at) const {
  at.positive("lr", lr);
  at.in_range("beta1", beta1, 0.0, 0.999999);
  at.in_range("beta2", beta2, 0.0, 0.999999999);
  at.positive("eps", eps);
  at.non_negative("weight_decay", weight_decay);
  at.in_range("lr_decay_start_episode", lr_decay_start_episode, 0, 100'000'000);
  at.in_range("lr_decay_episodes", lr_decay_episodes, 0, 100'000'000);
  at.positive("lr_final", lr_final);
  at.require(lr_decay_episodes == 0 || lr_final <= lr, "lr_final", "must be <= lr when the rate decays");
}

double AdamConfig::learning_rate(std::uint64_t episodes_done) const {
  const auto start = static_cast<std::uint64_t>(lr_decay_start_episode);
  if (lr_decay_episodes == 0 || episodes_done <= start) return lr;
  const double t = std::min(1.0, static_cast<double>(episodes_done - start) / lr_decay_episodes);
  return lr_final + (lr - lr_final) * 0.5 * (1.0 + std::cos(std::numbers::pi * t));
}

void SnnTrainingConfig::validate(const config::Checker& at) const {
  at.in_range("truncation_steps", truncation_steps, 0, 1'000'000);
  loss.validate(at.at("loss"));
  optimiser.validate(at.at("optimiser"));
}

void SnnConfig::validate(const config::Checker& at) const {
  model.validate(at.at("model"));
  training.validate(at.at("training"));
}

std::optional<std::string> first_difference(const SnnModelConfig& a, const SnnModelConfig& b) {
  const YAML::Node na = config::YamlWriter::to_node(a);
  const YAML::Node nb = config::YamlWriter::to_node(b);
  for (const auto& kv : na) {
    const auto key = kv.first.as<std::string>();
    YAML::Emitter ea, eb;
    ea << kv.second;
    eb << nb[key];
    if (std::string(ea.c_str()) != eb.c_str()) return fmt::format("{}: {} vs {}", key, ea.c_str(), eb.c_str());
  }
  return std::nullopt;
}

}  // namespace spikeservo::snn
