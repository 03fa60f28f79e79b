#include "spikeservo/common/episode_ids.hpp"

#include <unistd.h>

#include <chrono>

namespace spikeservo {

std::uint32_t episode_id_base() {
  const auto now = static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
  return 1 + static_cast<std::uint32_t>((now ^ (static_cast<std::uint64_t>(getpid()) << 20)) % 0x40000000ULL);
}

}  // namespace spikeservo
