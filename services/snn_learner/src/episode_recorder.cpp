#include "spikeservo/snn_learner/episode_recorder.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace spikeservo::learner {

namespace {
// "3 steps (first: 17)" for the unset entries of `have` among the first `steps`.
std::optional<std::string> gaps(const std::vector<std::uint8_t>& have, std::uint32_t steps) {
  std::uint32_t count = 0, first = 0;
  for (std::uint32_t k = steps; k-- > 0;) {
    if (!have[k]) {
      ++count;
      first = k;
    }
  }
  if (count == 0) return std::nullopt;
  return fmt::format("{} step{} (first: {})", count, count == 1 ? "" : "s", first);
}
}  // namespace

EpisodeRecorder::EpisodeRecorder(std::uint32_t capacity) {
  obs_.resize(snn::kObsDim, capacity);
  cmd_.resize(snn::kCmdDim, capacity);
  have_features_.reserve(capacity);
  have_command_.reserve(capacity);
  visible_.reserve(capacity);
  camera_s_.reserve(capacity);
}

void EpisodeRecorder::begin(std::uint32_t episode_id, std::uint32_t num_steps) {
  episode_id_ = episode_id;
  num_steps_ = num_steps;
  if (obs_.cols() < num_steps) {
    obs_.resize(snn::kObsDim, num_steps);
    cmd_.resize(snn::kCmdDim, num_steps);
  }
  obs_.leftCols(num_steps).setZero();
  cmd_.leftCols(num_steps).setZero();
  have_features_.assign(num_steps, 0);
  have_command_.assign(num_steps, 0);
  visible_.assign(num_steps, 0);
  camera_s_.assign(num_steps, 0.0);
  ignored_ = 0;
}

bool EpisodeRecorder::add_features(const FeatureVector& f) {
  if (f.episode_id != episode_id_ || f.step >= num_steps_ || have_features_[f.step] || !observation_in_range(f.o)) {
    ++ignored_;
    return false;
  }
  for (int j = 0; j < snn::kObsDim; ++j) obs_(j, f.step) = f.o[static_cast<std::size_t>(j)];
  have_features_[f.step] = 1;
  visible_[f.step] = f.visible ? 1 : 0;
  camera_s_[f.step] = f.compute_time_s;
  return true;
}

bool EpisodeRecorder::add_command(const VelocityCommand& c) {
  if (c.source != CommandSource::Expert || c.episode_id != episode_id_ || c.step >= num_steps_ ||
      have_command_[c.step] || !(c.v_W.array().abs() <= kMaxLabelSpeed_mps).all()) {  // NaN fails too
    ++ignored_;
    return false;
  }
  cmd_.col(c.step) = c.v_W.cast<float>();
  have_command_[c.step] = 1;
  return true;
}

std::optional<std::string> EpisodeRecorder::missing(std::uint32_t steps) const {
  if (steps > num_steps_) return fmt::format("physics reports {} steps of a {}-step episode", steps, num_steps_);
  const auto f = gaps(have_features_, steps);
  const auto c = gaps(have_command_, steps);
  if (!f && !c) return std::nullopt;
  std::string why;
  if (f) why = "missing Features for " + *f;
  if (c) why += (why.empty() ? "missing" : ", and") + std::string(" expert Commands for ") + *c;
  return why;
}

bool EpisodeRecorder::complete(std::uint32_t steps) const {
  if (steps > num_steps_) return false;
  const auto all = [steps](const std::vector<std::uint8_t>& have) {
    return std::all_of(have.begin(), have.begin() + steps, [](std::uint8_t h) { return h != 0; });
  };
  return all(have_features_) && all(have_command_);
}

double EpisodeRecorder::marker_lost_fraction(std::uint32_t steps) const {
  steps = std::min(steps, num_steps_);
  if (steps == 0) return 0.0;
  const auto seen = std::count(visible_.begin(), visible_.begin() + steps, std::uint8_t{1});
  return 1.0 - static_cast<double>(seen) / steps;
}

double EpisodeRecorder::camera_time_s(std::uint32_t steps) const {
  steps = std::min(steps, num_steps_);
  double s = 0.0;
  for (std::uint32_t k = 0; k < steps; ++k) s += camera_s_[k];
  return s;
}

}  // namespace spikeservo::learner
