#pragma once

#include <string_view>

namespace spikeservo {

// Sets up spdlog's default logger: stderr, "[time] [node] [level] message". Throws
// std::invalid_argument on an unknown level (trace, debug, info, warn, error, critical, off).
void init_logging(std::string_view node, std::string_view level);

}  // namespace spikeservo
