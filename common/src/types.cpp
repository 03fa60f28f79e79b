#include "spikeservo/common/types.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace spikeservo {

std::string_view to_string(CommandSource source) {
  switch (source) {
    case CommandSource::None: return "none";
    case CommandSource::Expert: return "expert";
    case CommandSource::Snn: return "snn";
    case CommandSource::External: return "external";
  }
  return "invalid";
}

std::optional<CommandSource> parse_command_source(std::string_view text) {
  for (auto s : {CommandSource::None, CommandSource::Expert, CommandSource::Snn, CommandSource::External}) {
    if (text == to_string(s)) return s;
  }
  return std::nullopt;
}

std::string_view to_string(EpisodeOutcome outcome) {
  switch (outcome) {
    case EpisodeOutcome::None: return "none";
    case EpisodeOutcome::Completed: return "completed";
    case EpisodeOutcome::Crashed: return "crashed";
    case EpisodeOutcome::OutOfBounds: return "out_of_bounds";
    case EpisodeOutcome::Aborted: return "aborted";
    case EpisodeOutcome::Rejected: return "rejected";
    case EpisodeOutcome::SourceLost: return "source_lost";
  }
  return "invalid";
}

bool observation_in_range(const std::array<float, 6>& o) {
  for (std::size_t j = 0; j < o.size(); ++j) {
    if (!(o[j] >= kObservationLo[j] && o[j] <= kObservationHi[j])) return false;  // NaN fails both
  }
  return true;
}

bool clamp_observation(std::array<float, 6>& o) {
  bool changed = false;
  for (std::size_t j = 0; j < o.size(); ++j) {
    const float v = std::isfinite(o[j]) ? std::clamp(o[j], kObservationLo[j], kObservationHi[j]) : 0.0F;
    if (std::memcmp(&v, &o[j], sizeof v) != 0) {
      o[j] = v;
      changed = true;
    }
  }
  return changed;
}

std::string_view node_state_name(std::uint8_t state) {
  switch (state) {
    case 0: return "starting";
    case 1: return "idle";
    case 2: return "running";
    case 3: return "stopping";
    default: return "?";
  }
}

}  // namespace spikeservo
