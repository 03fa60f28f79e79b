#pragma once
// A worker's namespace (docs/architecture.md, "Workers and namespaces"): the services of one
// vehicle simulation share one, and their per-worker topics and node names carry it, in ROS 2's
// convention (rt/<namespace>/spikeservo/state, node "<namespace>/physics"). Empty: no namespace,
// the single set of before.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace spikeservo {

// Why `ns` is not a valid namespace (a letter, then up to 31 letters, digits or '_'), or nullopt.
// Empty is valid.
std::optional<std::string> namespace_problem(std::string_view ns);
// The node name a service reports in NodeStatus: "<namespace>/<node>", or "<node>" without one.
std::string qualified_node_name(std::string_view ns, std::string_view node);
// The namespace of a qualified node name ("w1/physics" -> "w1", "physics" -> "").
std::string_view namespace_of(std::string_view qualified_node);
// The worker namespaces of a set of N workers: none for one ({""}), else w1 .. wN.
std::string worker_namespace(std::uint32_t index, std::uint32_t workers);

}  // namespace spikeservo
