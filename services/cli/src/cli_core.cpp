#include "spikeservo/cli/cli_core.hpp"

#include "spikeservo/common/worker_namespace.hpp"
#include "spikeservo/snn/csv_table.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <map>
#include <string_view>

namespace spikeservo::cli {

std::vector<std::string> worker_lines(const std::vector<NodeReport>& nodes) {
  static constexpr std::array<std::string_view, 4> kServices{"physics", "camera", "expert", "snn_inference"};
  std::map<std::string, std::map<std::string, const NodeReport*>> by_worker;
  for (const NodeReport& n : nodes) {
    const std::string_view ns = namespace_of(n.node);
    if (ns.empty()) continue;
    by_worker[std::string(ns)][n.node.substr(ns.size() + 1)] = &n;
  }
  std::vector<std::string> lines;
  for (const auto& [ns, services] : by_worker) {
    std::vector<std::string> up, missing;
    for (const std::string_view s : kServices) (services.count(std::string(s)) ? up : missing).emplace_back(s);
    const auto physics = services.find("physics");
    std::string line = "worker " + ns + ": ";
    if (physics == services.end()) {
      line += "no physics";
    } else {
      const NodeReport& p = *physics->second;
      line += fmt::format("{} episode {} step {}", node_state_name(p.state), p.episode_id, p.step);
    }
    if (!up.empty()) line += fmt::format("; {} up", fmt::join(up, ", "));
    if (!missing.empty()) line += fmt::format("; {} not seen", fmt::join(missing, ", "));
    lines.push_back(std::move(line));
  }
  return lines;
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
  for (const NodeReport* n : present) {
    if (n->participant.empty()) missing.push_back(fmt::format("{}: reports no DDS participant id", n->node));
  }
  // An endpoint must have matched as many remote endpoints as the other wanted nodes serve its
  // topic with from the other side, and, by participant, each of those nodes: a foreign endpoint
  // on the topic adds to the count but is no wanted node's participant. A list at its bound
  // (EndpointReport::kMaxListedParticipants) may have left a wanted one out; the count alone decides then.
  for (const NodeReport* n : present) {
    for (const auto& e : n->endpoints) {
      std::uint32_t peers = 0;
      const std::size_t before = missing.size();
      for (const NodeReport* other : present) {
        if (other == n) continue;
        const auto serving = static_cast<std::uint32_t>(std::count_if(
            other->endpoints.begin(), other->endpoints.end(),
            [&](const EndpointReport& o) { return o.topic == e.topic && o.is_writer != e.is_writer; }));
        peers += serving;
        const bool listed = std::find(e.matched_participants.begin(), e.matched_participants.end(),
                                      other->participant) != e.matched_participants.end();
        const bool list_full = e.matched_participants.size() >= EndpointReport::kMaxListedParticipants;
        if (serving > 0 && !other->participant.empty() && !listed && !list_full) {
          missing.push_back(fmt::format("{}: {} {} has not matched {} ({} remote endpoints matched)", n->node,
                                        e.is_writer ? "writer" : "reader", e.topic, other->node, e.matched));
        }
      }
      if (missing.size() == before && e.matched < peers) {  // said once per endpoint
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

std::vector<Eigen::Vector3d> read_action_script(const std::filesystem::path& file, std::uint32_t steps) {
  static constexpr std::array<std::string_view, 3> kHeader{"vx", "vy", "vz"};
  Eigen::MatrixXd m;
  try {
    m = snn::read_csv(file, kHeader);
  } catch (const snn::CsvError& e) {
    throw std::invalid_argument(e.what());  // names the file and line
  }
  if (m.cols() < steps) {
    throw std::invalid_argument(fmt::format("{}: {} action rows for {} steps (one row per step, row k answers State(k))",
                                         file.string(), m.cols(), steps));
  }
  std::vector<Eigen::Vector3d> out;
  out.reserve(steps);
  for (std::uint32_t k = 0; k < steps; ++k) out.emplace_back(m(0, k), m(1, k), m(2, k));
  return out;
}

}  // namespace spikeservo::cli
