#pragma once
// Wires PhysicsSim to DDS: EpisodeRequest in, State and EpisodeStatus out, Command and
// SourceSelect in. Only plumbing and timing live here; the physics is in PhysicsSim.

#include "spikeservo/common/service_options.hpp"

namespace spikeservo::physics {

// Runs the physics service until SIGINT/SIGTERM. Returns the process exit code.
int run_physics_node(const ServiceOptions& options);

}  // namespace spikeservo::physics
