#include "spikeservo/snn_inference/snn_inference.hpp"

#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"

#include <fmt/format.h>

#include <array>
#include <chrono>
#include <exception>

namespace spikeservo::snn_inference {

void SnnInferenceConfig::validate(const config::Checker& at) const { model.validate(at.at("model")); }

namespace {

std::string describe(const WeightsInfo& w) {
  std::string s = fmt::format("version {} (crc32 {:08x}, {} episodes trained", w.version, w.crc32, w.episodes_trained);
  if (!w.note.empty()) s += fmt::format(", note \"{}\"", w.note);
  return s + ")";
}

}  // namespace

SnnInference::SnnInference(SnnInferenceConfig config) : config_(std::move(config)) {
  config_.validate(config::Checker{});
}

void SnnInference::load_file(const std::filesystem::path& path) {
  std::shared_ptr<const snn::SnnModel<float>> model;
  try {
    snn::SnnWeights w = snn::load_weights(path, &config_.model);
    model = std::make_shared<const snn::SnnModel<float>>(config_.model, std::move(w.params));
  } catch (const std::exception& e) {
    // CheckpointError messages start with the file name.
    throw config::ConfigError(fmt::format("cannot load weights: {}", e.what()));
  }
  fly(std::move(model), WeightsInfo{0, 0, 0, path.string(), {}});
}

OfferResult SnnInference::offer(const SnnWeightsUpdate& u) {
  const auto same = [&](const std::optional<WeightsInfo>& w) {
    return w && w->source == "SnnWeights" && w->version == u.version && w->crc32 == u.crc32;
  };
  if (same(active_info_)) {
    // A publisher that restarted from a checkpoint re-announces what it last stood behind; a set
    // it published after that checkpoint (and is about to publish again, or not) must not fly.
    if (pending_info_) {
      std::string message = fmt::format("SnnWeights version {} announced again: withdrew pending version {}", u.version,
                                        pending_info_->version);
      pending_.reset();
      pending_info_.reset();
      return {OfferOutcome::Withdrawn, std::move(message)};
    }
    return {OfferOutcome::Duplicate, fmt::format("ignored SnnWeights version {}: already flying", u.version)};
  }
  if (same(pending_info_)) {
    return {OfferOutcome::Duplicate, fmt::format("ignored SnnWeights version {}: already pending", u.version)};
  }
  std::shared_ptr<const snn::SnnModel<float>> model;
  try {
    snn::SnnWeights w = snn::unpack_weights_packet(u, &config_.model);
    model = std::make_shared<const snn::SnnModel<float>>(config_.model, std::move(w.params));
  } catch (const std::exception& e) {
    // unpack_weights_packet's messages start with "SnnWeights version N: ".
    const std::string what = e.what();
    const std::string prefix = fmt::format("SnnWeights version {}", u.version);
    return {OfferOutcome::Rejected, what.starts_with(prefix) ? "rejected " + what
                                                             : fmt::format("rejected {}: {}", prefix, what)};
  }
  WeightsInfo info{u.version, u.crc32, u.episodes_trained, "SnnWeights", u.note};
  std::string message = fmt::format("accepted SnnWeights {}: pending until the next episode", describe(info));
  if (pending_info_) message += fmt::format(" (replaces pending version {})", pending_info_->version);
  pending_ = std::move(model);
  pending_info_ = std::move(info);
  return {OfferOutcome::Pending, std::move(message)};
}

void SnnInference::on_episode_request(std::uint32_t episode_id) {
  if (!episode_ || *episode_ != episode_id) begin_episode(episode_id);
}

void SnnInference::begin_episode(std::uint32_t episode_id) {
  if (hooks_.before_boundary) hooks_.before_boundary(episode_id);
  episode_ = episode_id;
  at_episode_start_ = true;
  if (pending_) {
    auto model = std::move(pending_);
    WeightsInfo info = std::move(*pending_info_);
    pending_.reset();
    pending_info_.reset();
    fly(std::move(model), std::move(info));
    if (hooks_.swapped) hooks_.swapped(episode_id, *active_info_);
  } else if (policy_) {
    policy_->reset();
  }
}

void SnnInference::fly(std::shared_ptr<const snn::SnnModel<float>> model, WeightsInfo info) {
  if (policy_) {
    policy_->set_model(std::move(model));
    policy_->reset();
  } else {
    policy_.emplace(std::move(model));  // starts reset
  }
  active_info_ = std::move(info);
}

std::optional<SnnAnswer> SnnInference::step(const FeatureVector& f) {
  if (!episode_ || f.episode_id != *episode_ || (f.step == 0 && !at_episode_start_)) begin_episode(f.episode_id);
  at_episode_start_ = false;
  if (!policy_) return std::nullopt;

  // The camera's own rule for any other producer: a NaN, an infinity or a huge value let into the
  // LIF state would stay there, and every later command of the episode would be NaN.
  std::array<float, snn::kObsDim> clamped = f.o;
  if (clamp_observation(clamped)) ++out_of_range_observations_;
  const snn::ObsVec<float> o = Eigen::Map<const snn::ObsVec<float>>(clamped.data());
  const auto t0 = std::chrono::steady_clock::now();
  const snn::SnnStep<float> s = policy_->step(o);
  const auto t1 = std::chrono::steady_clock::now();

  SnnAnswer a;
  a.command.episode_id = f.episode_id;
  a.command.step = f.step;
  a.command.source = CommandSource::Snn;
  a.command.v_W = s.v_cmd_mps.cast<double>();
  a.command.yaw_rate_radps = 0.0;
  auto& t = a.telemetry;
  t.episode_id = f.episode_id;
  t.step = f.step;
  t.mean_rate = s.rate;
  t.spike_count = s.spikes;
  t.weights_version = active_info_->version;
  for (int j = 0; j < snn::kCmdDim; ++j) t.v_cmd[static_cast<std::size_t>(j)] = s.v_cmd_mps[j];
  t.compute_time_s = std::chrono::duration<double>(t1 - t0).count();
  return a;
}

}  // namespace spikeservo::snn_inference
