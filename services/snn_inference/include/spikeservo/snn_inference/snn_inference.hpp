#pragma once
// The SNN flying from Features: one SnnPolicy step per Features sample, answering with a Command
// (source SNN) and an SnnTelemetry sample. Weights come from a file at start and from SnnWeights
// messages later; a message is checked the moment it arrives (a bad one is rejected whole and the
// weights in use keep flying), and a good one is kept (the last `weights_kept` sets) and becomes
// the *newest*. Nothing here knows DDS.
//
// Episode boundaries are the Features samples that begin an episode (EpisodeTracker: another id,
// or step 0 again). At a boundary the LIF state is reset and the episode flies
//   - the version its Features name (EpisodeContext::snn_weights_version, from the request), so
//     several workers in flight at once each fly the version their episode was planned with;
//     a version not kept here is flown by nobody: no answers, and a clear reason (missing());
//   - else (version 0) the newest set received, as a hot swap at the episode boundary.

#include "spikeservo/common/episode_tracker.hpp"
#include "spikeservo/common/types.hpp"
#include "spikeservo/snn/snn_policy.hpp"
#include "spikeservo/snn_inference/snn_inference_config.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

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
  Pending,    // valid: the newest set, flown from the next episode boundary on (unless an episode names another)
  Duplicate,  // same version and CRC as the newest set (a latched replay): ignored
  Withdrawn,  // the flying set announced again while a newer one was pending: the newest message
              // wins, so the pending set is dropped and the flying one is the newest again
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
    // At every boundary, before the episode's weights are chosen. The node drains its SnnWeights
    // reader here (offer() may be called from inside), so weights that arrived just before the
    // episode are there for it.
    std::function<void(std::uint32_t episode_id)> before_boundary;
    // After a boundary changed the weights flown.
    std::function<void(std::uint32_t episode_id, const WeightsInfo& now_flying)> swapped;
  };

  explicit SnnInference(SnnInferenceConfig config);

  void set_hooks(Hooks hooks) { hooks_ = std::move(hooks); }

  // Loads a weights file and flies it at once (meant for start-up, before any episode). Throws
  // config::ConfigError with one clear line (the file and the first problem) for a missing,
  // corrupt or wrong-model file; the weights in use are then unchanged.
  void load_file(const std::filesystem::path& path);

  // Checks a weights message now (version, format, CRC-32, decode, model) and keeps a good one as
  // the newest. Never throws.
  OfferResult offer(const SnnWeightsUpdate& update);

  // A boundary now: resets the LIF state and picks the weights (`version` as in EpisodeContext).
  void begin_episode(std::uint32_t episode_id, std::uint32_t version = 0);

  // Answers one Features sample (a boundary first if it begins an episode), whether the marker
  // is visible or not and even if f.valid is false (the observation is then as given: zeros).
  // An observation outside the camera's range is flown as the camera would have sent it (a
  // non-finite component as 0, the rest clamped: clamp_observation) and counted.
  // nullopt when there are no weights to fly (none yet, or not the version the episode names).
  // Allocation-free except at a boundary.
  std::optional<SnnAnswer> step(const FeatureVector& f);

  [[nodiscard]] bool has_weights() const { return policy_.has_value(); }
  [[nodiscard]] const std::optional<WeightsInfo>& active() const { return active_info_; }
  // The newest set received, while it is not the one flying.
  [[nodiscard]] std::optional<WeightsInfo> pending() const;
  // Why the current episode has no weights to fly (it names a version not kept here), if so.
  [[nodiscard]] const std::optional<std::string>& missing() const { return missing_; }
  [[nodiscard]] std::optional<std::uint32_t> episode_id() const { return episode_.current(); }
  [[nodiscard]] const SnnInferenceConfig& config() const { return config_; }
  // Features samples stepped with weights loaded whose observation held a NaN, an infinity or a
  // value outside the camera's range (since construction).
  [[nodiscard]] std::uint64_t out_of_range_observations() const { return out_of_range_observations_; }
  // The policy's LIF state (for tests); requires has_weights().
  [[nodiscard]] const snn::SnnPolicy<float>& policy() const { return *policy_; }

 private:
  struct Kept {
    WeightsInfo info;
    std::shared_ptr<const snn::SnnModel<float>> model;
  };
  void fly(const Kept& set);
  void keep(Kept set);

  SnnInferenceConfig config_;
  Hooks hooks_;
  std::optional<snn::SnnPolicy<float>> policy_;
  std::optional<WeightsInfo> active_info_;
  std::vector<Kept> kept_;                  // accepted sets, oldest first, at most config.weights_kept
  std::optional<std::size_t> newest_;        // index into kept_ of the newest message (none: only a file)
  EpisodeTracker episode_;
  bool flying_ = false;                      // the current episode has its weights
  std::optional<std::string> missing_;
  std::uint64_t out_of_range_observations_ = 0;
};

}  // namespace spikeservo::snn_inference
