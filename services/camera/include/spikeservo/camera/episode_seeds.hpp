#pragma once
// The noise seed of each recent episode, as physics announces it in EpisodeStatus(STARTED), and
// whether a State whose episode has no seed yet is worth waiting for. State(0) may overtake its
// STARTED (another topic), so the camera waits for it briefly; but a State of an episode that
// physics never started (a stray or hostile publisher) must not stall the camera once per id.
// So after one wait that timed out, the camera does not wait again until a STARTED arrives.

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>

namespace spikeservo::camera {

class EpisodeSeeds {
 public:
  static constexpr std::size_t kKept = 64;

  // A STARTED status: remembers the seed and makes waiting worthwhile again.
  void started(std::uint32_t episode_id, std::uint64_t seed);
  [[nodiscard]] std::optional<std::uint64_t> find(std::uint32_t episode_id) const;
  // False after a wait timed out, until the next STARTED.
  [[nodiscard]] bool worth_waiting() const { return armed_; }
  // A wait for `episode_id`'s seed timed out.
  void missed() { armed_ = false; }
  [[nodiscard]] std::size_t size() const { return seeds_.size(); }

 private:
  std::map<std::uint32_t, std::uint64_t> seeds_;
  bool armed_ = true;
};

}  // namespace spikeservo::camera
