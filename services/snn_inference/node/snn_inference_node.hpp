#pragma once
// Wires SnnInference to DDS: answers every Features sample with a Command (source SNN) and an
// SnnTelemetry sample; takes SnnWeights (latched) and EpisodeRequest (episode boundaries).

#include "spikeservo/common/service_options.hpp"

#include <string>

namespace spikeservo::snn_inference {

// `weights_file`: the --weights flag; non-empty overrides the config's weights_file.
int run_snn_inference_node(const ServiceOptions& options, const std::string& weights_file);

}  // namespace spikeservo::snn_inference
