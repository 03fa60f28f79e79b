#pragma once
// The one rule for "a new episode began", for every service that keeps state across the steps of
// an episode and reads per-step samples (the expert and the camera from State, the camera
// pipeline, snn_inference from Features): a sample of another episode id, or step 0 again (the
// same request flown once more, which must reproduce the first flight). What the new episode needs
// (seed, steps, weights version) comes with the sample itself (EpisodeContext): nothing waits for
// another topic.

#include <cstdint>
#include <optional>

namespace spikeservo {

class EpisodeTracker {
 public:
  // Whether the sample (episode_id, step) begins an episode; it becomes the current one.
  bool begins(std::uint32_t episode_id, std::uint32_t step) {
    const bool begins = !current_ || *current_ != episode_id || step == 0;
    current_ = episode_id;
    return begins;
  }
  // The episode of the last sample; nullopt before the first.
  [[nodiscard]] std::optional<std::uint32_t> current() const { return current_; }
  // Forget the current episode: the next sample begins one, whatever its id.
  void reset() { current_.reset(); }

 private:
  std::optional<std::uint32_t> current_;
};

}  // namespace spikeservo
