#include "spikeservo/snn_inference/snn_inference.hpp"

#include "spikeservo/snn/snn_checkpoint.hpp"
#include "spikeservo/snn/snn_weights_packet.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <exception>

namespace spikeservo::snn_inference {

void SnnInferenceConfig::validate(const config::Checker& at) const {
  model.validate(at.at("model"));
  at.in_range("weights_kept", weights_kept, 1U, 64U);
}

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
  fly({WeightsInfo{0, 0, 0, path.string(), {}}, std::move(model)});
}

namespace {
bool same_set(const WeightsInfo& w, std::uint32_t version, std::uint32_t crc32) {
  return w.source == "SnnWeights" && w.version == version && w.crc32 == crc32;
}
}  // namespace

std::optional<WeightsInfo> SnnInference::pending() const {
  if (!newest_) return std::nullopt;
  const WeightsInfo& n = kept_[*newest_].info;
  if (active_info_ && same_set(*active_info_, n.version, n.crc32)) return std::nullopt;
  return n;
}

OfferResult SnnInference::offer(const SnnWeightsUpdate& u) {
  if (newest_ && same_set(kept_[*newest_].info, u.version, u.crc32)) {
    const bool flying = active_info_ && same_set(*active_info_, u.version, u.crc32);
    return {OfferOutcome::Duplicate,
            fmt::format("ignored SnnWeights version {}: already {}", u.version, flying ? "flying" : "the newest")};
  }
  if (active_info_ && same_set(*active_info_, u.version, u.crc32)) {
    // A publisher that restarted from a checkpoint re-announces what it last stood behind; a set
    // it published after that checkpoint (and is about to publish again, or not) must not fly.
    const auto withdrawn = pending();
    if (withdrawn) kept_.erase(kept_.begin() + static_cast<std::ptrdiff_t>(*newest_));
    newest_.reset();
    for (std::size_t k = 0; k < kept_.size(); ++k) {
      if (same_set(kept_[k].info, u.version, u.crc32)) newest_ = k;
    }
    if (withdrawn) {
      return {OfferOutcome::Withdrawn, fmt::format("SnnWeights version {} announced again: withdrew pending version {}",
                                                   u.version, withdrawn->version)};
    }
    return {OfferOutcome::Duplicate, fmt::format("ignored SnnWeights version {}: already flying", u.version)};
  }
  // A set already kept (a learner re-announcing the versions its next plans are pinned to, or the
  // weights topic's history replayed): nothing changes, and the newest stays the newest.
  if (std::any_of(kept_.begin(), kept_.end(), [&](const Kept& k) { return same_set(k.info, u.version, u.crc32); })) {
    return {OfferOutcome::Duplicate, fmt::format("ignored SnnWeights version {}: already kept", u.version)};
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
  std::string message = fmt::format("accepted SnnWeights {}: the newest, flown from the next episode", describe(info));
  if (const auto before = pending()) message += fmt::format(" (replaces pending version {})", before->version);
  keep({std::move(info), std::move(model)});
  return {OfferOutcome::Pending, std::move(message)};
}

void SnnInference::keep(Kept set) {
  // A version published again with other contents (a learner resumed from an older checkpoint)
  // replaces the earlier set of that number.
  std::erase_if(kept_, [&](const Kept& k) { return k.info.version == set.info.version; });
  while (kept_.size() >= config_.weights_kept) kept_.erase(kept_.begin());
  kept_.push_back(std::move(set));
  newest_ = kept_.size() - 1;
}

void SnnInference::begin_episode(std::uint32_t episode_id, std::uint32_t version) {
  if (hooks_.before_boundary) hooks_.before_boundary(episode_id);
  missing_.reset();
  const Kept* want = nullptr;
  if (version != 0) {
    for (const Kept& k : kept_) {
      if (k.info.version == version) want = &k;
    }
    if (want == nullptr && !(active_info_ && active_info_->source == "SnnWeights" && active_info_->version == version)) {
      std::string have;
      for (const Kept& k : kept_) have += fmt::format("{}{}", have.empty() ? "" : ", ", k.info.version);
      missing_ = fmt::format("episode {} flies SnnWeights version {}, which this snn_inference does not have (it has {})",
                             episode_id, version, have.empty() ? "none" : have);
    }
  } else if (newest_) {
    want = &kept_[*newest_];
  }
  if (want != nullptr && !(active_info_ && same_set(*active_info_, want->info.version, want->info.crc32))) {
    fly(*want);
    if (hooks_.swapped) hooks_.swapped(episode_id, *active_info_);
  } else if (policy_) {
    policy_->reset();
  }
}

void SnnInference::fly(const Kept& set) {
  if (policy_) {
    policy_->set_model(set.model);
    policy_->reset();
  } else {
    policy_.emplace(set.model);  // starts reset
  }
  active_info_ = set.info;
}

std::optional<SnnAnswer> SnnInference::step(const FeatureVector& f) {
  if (episode_.begins(f.episode_id, f.step)) begin_episode(f.episode_id, f.episode.snn_weights_version);
  if (!policy_ || missing_) return std::nullopt;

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
