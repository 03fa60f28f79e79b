#include "spikeservo/camera/episode_seeds.hpp"

namespace spikeservo::camera {

void EpisodeSeeds::started(std::uint32_t episode_id, std::uint64_t seed) {
  seeds_[episode_id] = seed;
  while (seeds_.size() > kKept) seeds_.erase(seeds_.begin());
  armed_ = true;
}

std::optional<std::uint64_t> EpisodeSeeds::find(std::uint32_t episode_id) const {
  const auto it = seeds_.find(episode_id);
  if (it == seeds_.end()) return std::nullopt;
  return it->second;
}

}  // namespace spikeservo::camera
