#pragma once
// Config files give timeouts in seconds (double); waits take std::chrono durations.

#include <chrono>

namespace spikeservo {

inline std::chrono::milliseconds seconds_to_ms(double seconds) {
  return std::chrono::milliseconds(static_cast<long long>(seconds * 1e3));
}

}  // namespace spikeservo
