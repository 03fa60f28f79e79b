#pragma once

#include "spikeservo/common/service_options.hpp"
#include "spikeservo/snn_learner/learner_config.hpp"

namespace spikeservo::learner {

int run_learner_node(const ServiceOptions& options, const LearnerRunOptions& run);

}  // namespace spikeservo::learner
