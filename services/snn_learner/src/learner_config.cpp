#include "spikeservo/snn_learner/learner_config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace spikeservo::learner {

bool parse_config_enum(std::string_view text, DaggerMode& out) {
  if (text == "episode") {
    out = DaggerMode::Episode;
  } else if (text == "step") {
    out = DaggerMode::Step;
  } else {
    return false;
  }
  return true;
}

std::string_view to_string(DaggerMode mode) { return mode == DaggerMode::Episode ? "episode" : "step"; }

void CurriculumConfig::validate(const config::Checker& at) const {
  at.require(start_steps > 0, "start_steps", "must be > 0");
  at.require(end_steps > 0, "end_steps", "must be > 0");
}

void DaggerConfig::validate(const config::Checker& at) const { at.in_range("beta", beta, 0.0, 1.0); }

void LearnerConfig::validate(const config::Checker& at) const {
  at.require(episodes > 0, "episodes", "must be > 0");
  curriculum.validate(at.at("curriculum"));
  dagger.validate(at.at("dagger"));
  at.require(publish_every > 0, "publish_every", "must be > 0");
  at.require(checkpoint_every > 0, "checkpoint_every", "must be > 0");
  at.require(max_attempts > 0, "max_attempts", "must be > 0");
  at.require(workers >= 1 && workers <= kMaxWorkers, "workers", fmt::format("must be 1 to {}", kMaxWorkers));
  at.positive("connect_timeout_s", connect_timeout_s);
  at.non_negative("sample_grace_s", sample_grace_s);
  at.non_negative("episode_timeout_s", episode_timeout_s);
  snn.validate(at.at("snn"));
}

std::uint32_t curriculum_steps(const CurriculumConfig& c, std::uint32_t index, std::uint32_t episodes) {
  const std::uint32_t ramp = c.ramp_episodes > 0 ? c.ramp_episodes : episodes;
  // Fraction of the ramp behind episode `index`; a one-episode ramp starts and ends at once.
  double f = index == 0 ? 0.0 : 1.0;
  if (ramp > 1) f = std::min(1.0, static_cast<double>(index) / static_cast<double>(ramp - 1));
  const double steps = static_cast<double>(c.start_steps) + f * (static_cast<double>(c.end_steps) - c.start_steps);
  return static_cast<std::uint32_t>(std::lround(steps));
}

void LearnerRunOptions::append_overrides(std::vector<std::string>& overrides) const {
  if (episodes) overrides.push_back(fmt::format("episodes={}", *episodes));
  if (dagger_beta) overrides.push_back(fmt::format("dagger.beta={}", *dagger_beta));
  if (!run_dir.empty()) overrides.push_back("run_dir=" + run_dir);
  if (workers) overrides.push_back(fmt::format("workers={}", *workers));
}

}  // namespace spikeservo::learner
