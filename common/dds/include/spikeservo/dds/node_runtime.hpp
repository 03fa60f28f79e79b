#pragma once
// What every service node needs before its first DDS entity: logging, heap tuning, the signal
// thread, and participant options resolved from flags and environment.

#include "spikeservo/common/service_options.hpp"
#include "spikeservo/dds/participant.hpp"
#include "spikeservo/dds/shutdown_signal.hpp"

#include <memory>
#include <thread>

namespace spikeservo::dds {

struct NodeRuntime {
  std::unique_ptr<ShutdownSignal> shutdown;  // created first: DDS threads inherit its signal mask
  ParticipantOptions participant;
  std::string ns;    // the worker namespace of the node's per-worker topics ("" = none)
  std::string node;  // the name it reports in NodeStatus: "<ns>/<service>" or "<service>"
  // With SPIKESERVO_EXIT_WITH_PID=<pid> set, shuts the node down cleanly once that process is
  // gone. Tests set it to their own pid, so services never outlive a crashed or killed test.
  std::jthread parent_watch;
};

// Sets up logging and the allocator, installs the shutdown signal and resolves the participant.
NodeRuntime make_node_runtime(const ServiceOptions& options);

}  // namespace spikeservo::dds
