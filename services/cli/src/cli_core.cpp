#include "spikeservo/cli/cli_core.hpp"

#include <algorithm>
#include <fmt/format.h>

namespace spikeservo::cli {

std::string_view node_state_name(std::uint8_t state) {
  switch (state) {
    case 0: return "starting";
    case 1: return "idle";
    case 2: return "running";
    case 3: return "stopping";
    default: return "?";
  }
}

std::vector<std::string> missing_wiring(const std::vector<NodeReport>& seen, const std::vector<std::string>& wanted) {
  std::vector<std::string> missing;
  std::vector<const NodeReport*> present;
  for (const auto& name : wanted) {
    const auto it = std::find_if(seen.begin(), seen.end(), [&](const NodeReport& n) { return n.node == name; });
    if (it == seen.end()) {
      missing.push_back(fmt::format("{}: not seen on the domain", name));
    } else {
      present.push_back(&*it);
    }
  }
  // An endpoint must have matched every wanted peer that serves its topic from the other side.
  for (const NodeReport* n : present) {
    for (const auto& e : n->endpoints) {
      std::uint32_t peers = 0;
      for (const NodeReport* other : present) {
        if (other == n) continue;
        peers += static_cast<std::uint32_t>(std::count_if(other->endpoints.begin(), other->endpoints.end(),
                                                          [&](const EndpointReport& o) {
                                                            return o.topic == e.topic && o.is_writer != e.is_writer;
                                                          }));
      }
      if (e.matched < peers) {
        missing.push_back(fmt::format("{}: {} {} matched {} of {} peers", n->node, e.is_writer ? "writer" : "reader",
                                      e.topic, e.matched, peers));
      }
    }
  }
  return missing;
}

nlohmann::ordered_json episode_summary(const EpisodeSummaryInput& in) {
  const auto& s = in.status;
  nlohmann::ordered_json j;
  j["episode"] = s.episode_id;
  j["status"] = std::string(to_string(s.outcome));
  j["steps"] = s.steps_completed;
  j["final_error_m"] = (s.final_p_W - in.target_W).norm();
  j["final_pos_m"] = {s.final_p_W.x(), s.final_p_W.y(), s.final_p_W.z()};
  j["missed_deadlines"] = s.missed_deadlines;
  j["rejected_commands"] = s.rejected_commands;
  j["seed"] = in.request.seed;
  j["source"] = std::string(to_string(in.request.source));
  j["initial_pos_m"] = {in.request.pose.p_W.x(), in.request.pose.p_W.y(), in.request.pose.p_W.z()};
  j["reason"] = s.reason;
  j["sim_time_s"] = s.sim_time_s;
  j["wall_time_s"] = s.wall_time_s;
  j["steps_per_s"] = s.wall_time_s > 0.0 ? s.steps_completed / s.wall_time_s : 0.0;
  j["transport"] = in.transport;
  return j;
}

}  // namespace spikeservo::cli
