#pragma once
// The SNN flying from Features: one SnnPolicy step per Features sample, answering with a Command
// (source SNN) and an SnnTelemetry sample. Weights come from a file at start and from SnnWeights
// messages later; a message is checked the moment it arrives (a bad one is rejected whole and the
// weights in use keep flying) and a good one waits as *pending* until the next episode boundary,
// where it is swapped in and the LIF state is reset. Nothing here knows DDS.
//
// Episode boundaries (each applies the pending weights, if any, and resets the hidden state):
//   - on_episode_request(id) with an id other than the current episode's;
//   - step(f) with f.episode_id other than the current episode's;
//   - step(f) with f.step == 0 (a re-run of the same id), unless the boundary just happened and
//     no Features were stepped since (an EpisodeRequest followed by its own Features(step 0)
//     resets once).

#include "spikeservo/common/types.hpp"
#include "spikeservo/snn/snn_policy.hpp"
#include "spikeservo/snn_inference/snn_inference_config.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace spikeservo::snn_inference {

// Where a set of weights came from. Weights from a file have version 0 (the SnnWeights topic
// never carries version 0, so every published set counts as new against them).
struct WeightsInfo {
  std::uint32_t version = 0;
  std::uint32_t crc32 = 0;  // of the message's blob; 0 for a file
  std::uint32_t episodes_trained = 0;
  std::string source;       // the file path, or "SnnWeights"
  std::string note;
};

enum class OfferOutcome : std::uint8_t {
  Pending,    // valid: swapped in at the next episode boundary (replacing any earlier pending set)
  Duplicate,  // same version and CRC as the active or pending set (a latched replay): ignored
  Withdrawn,  // the active set announced again while another was pending: the newest message wins,
              // so the pending set is dropped and the active one keeps flying
  Rejected,   // failed a check; nothing changed
};

struct OfferResult {
  OfferOutcome outcome = OfferOutcome::Rejected;
  std::string message;  // one log line: "rejected SnnWeights version 5: CRC-32 mismatch (...)"
};

struct SnnAnswer {
  VelocityCommand command;        // source Snn, same episode_id and step, yaw rate 0
  SnnTelemetrySample telemetry;
};

class SnnInference {
 public:
  struct Hooks {
    // At every boundary, before the pending weights are applied. The node drains its SnnWeights
    // reader here (offer() may be called from inside), so weights that arrived just before the
    // episode are the ones it flies.
    std::function<void(std::uint32_t episode_id)> before_boundary;
    // After pending weights were swapped in at a boundary.
    std::function<void(std::uint32_t episode_id, const WeightsInfo& now_flying)> swapped;
  };

  explicit SnnInference(SnnInferenceConfig config);

  void set_hooks(Hooks hooks) { hooks_ = std::move(hooks); }

  // Loads a weights file and flies it at once (meant for start-up, before any episode). Throws
  // config::ConfigError with one clear line (the file and the first problem) for a missing,
  // corrupt or wrong-model file; the weights in use are then unchanged.
  void load_file(const std::filesystem::path& path);

  // Checks a weights message now (version, format, CRC-32, decode, model) and keeps a good one as
  // pending. Never throws.
  OfferResult offer(const SnnWeightsUpdate& update);

  // An EpisodeRequest was seen: a boundary if `episode_id` is not the current episode.
  void on_episode_request(std::uint32_t episode_id);
  // A boundary now: applies the pending weights (if any) and resets the LIF state.
  void begin_episode(std::uint32_t episode_id);

  // Answers one Features sample (a boundary first if the rules above say so), whether the marker
  // is visible or not and even if f.valid is false (the observation is then as given: zeros).
  // An observation outside the camera's range is flown as the camera would have sent it (a
  // non-finite component as 0, the rest clamped: clamp_observation) and counted.
  // nullopt when no weights have been loaded yet. Allocation-free except at a boundary.
  std::optional<SnnAnswer> step(const FeatureVector& f);

  [[nodiscard]] bool has_weights() const { return policy_.has_value(); }
  [[nodiscard]] const std::optional<WeightsInfo>& active() const { return active_info_; }
  [[nodiscard]] const std::optional<WeightsInfo>& pending() const { return pending_info_; }
  [[nodiscard]] std::optional<std::uint32_t> episode_id() const { return episode_; }
  [[nodiscard]] const SnnInferenceConfig& config() const { return config_; }
  // Features samples stepped with weights loaded whose observation held a NaN, an infinity or a
  // value outside the camera's range (since construction).
  [[nodiscard]] std::uint64_t out_of_range_observations() const { return out_of_range_observations_; }
  // The policy's LIF state (for tests); requires has_weights().
  [[nodiscard]] const snn::SnnPolicy<float>& policy() const { return *policy_; }

 private:
  void fly(std::shared_ptr<const snn::SnnModel<float>> model, WeightsInfo info);

  SnnInferenceConfig config_;
  Hooks hooks_;
  std::optional<snn::SnnPolicy<float>> policy_;
  std::optional<WeightsInfo> active_info_;
  std::shared_ptr<const snn::SnnModel<float>> pending_;
  std::optional<WeightsInfo> pending_info_;
  std::optional<std::uint32_t> episode_;
  bool at_episode_start_ = false;  // a boundary happened and no Features were stepped since
  std::uint64_t out_of_range_observations_ = 0;
};

}  // namespace spikeservo::snn_inference
