#pragma once
// DDS-free logic of the operator CLI: which peers a set of nodes still lacks, and the one-line
// JSON summary of an episode.

#include "spikeservo/common/types.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace spikeservo::cli {

// NodeStatus samples as domain types (common/types.hpp).
using spikeservo::EndpointReport;
using spikeservo::NodeReport;

using spikeservo::node_state_name;

// What keeps `wanted` from being a connected service set: nodes not seen, and endpoints that have
// matched fewer endpoints than the other wanted nodes serve their topic with from the other side,
// or not the participant of each such node (so a foreign endpoint on the topic cannot stand in
// for one). Empty = ready.
std::vector<std::string> missing_wiring(const std::vector<NodeReport>& seen, const std::vector<std::string>& wanted);

// One line per worker namespace among `nodes`, sorted: what its physics is doing and which of its
// services (physics, camera, expert, snn_inference) are up or not seen, e.g.
// "worker w1: running episode 12 step 40; physics, camera, expert, snn_inference up". Nodes
// without a namespace make no line.
std::vector<std::string> worker_lines(const std::vector<NodeReport>& nodes);

struct EpisodeSummaryInput {
  EpisodeRequest request;
  EpisodeStatus status;
  Eigen::Vector3d target_W = Eigen::Vector3d::Zero();
  std::string transport;  // "dds" or "in-process"
};

// The JSON line `spikeservo episode` prints: episode, status, steps, final_error_m, final_pos_m,
// missed_deadlines, rejected_commands, and context (seed, source, reason, timing).
nlohmann::ordered_json episode_summary(const EpisodeSummaryInput& in);


// `spikeservo episode --actions FILE`: a CSV with the header vx,vy,vz and one row per step (row k
// answers State(k)) [m/s, world frame]. Throws std::invalid_argument naming the file and line for a
// bad file, or when it has fewer rows than `steps`.
std::vector<Eigen::Vector3d> read_action_script(const std::filesystem::path& file, std::uint32_t steps);

}  // namespace spikeservo::cli
