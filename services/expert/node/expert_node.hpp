#pragma once
// Wires PidExpert to DDS: answers every State with a Command (source EXPERT).

#include "spikeservo/common/service_options.hpp"

namespace spikeservo::expert {

int run_expert_node(const ServiceOptions& options);

}  // namespace spikeservo::expert
