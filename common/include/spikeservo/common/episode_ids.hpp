#pragma once
// Episode ids pair a request with its samples and status. Every requester (the CLI, the learner,
// the evaluator) draws its ids from here: a base unique to the process (clock and pid), then
// consecutive ids, so a restarted requester never reuses an id that physics or a recorder has
// seen, and two requesters on one domain do not collide.

#include <cstdint>

namespace spikeservo {

// A base in [1, 2^30]: the process may use base, base + 1, ... for about 2^31 ids without
// wrapping past 0 (ids are uint32; 0 is never valid).
std::uint32_t episode_id_base();

class EpisodeIds {
 public:
  EpisodeIds() : next_(episode_id_base()) {}
  explicit EpisodeIds(std::uint32_t base) : next_(base) {}
  std::uint32_t next() { return next_++; }

 private:
  std::uint32_t next_;
};

}  // namespace spikeservo
