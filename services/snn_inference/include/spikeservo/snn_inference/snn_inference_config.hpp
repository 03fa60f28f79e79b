#pragma once
// The SNN inference service (deploy/config/snn_inference.yaml): which weights to fly at start and
// which model every weights set must be for.

#include "spikeservo/common/config.hpp"
#include "spikeservo/snn/snn_config.hpp"

#include <string>

namespace spikeservo::snn_inference {

struct SnnInferenceConfig {
  // A safetensors weights file loaded at start (relative paths: from the working directory);
  // empty = fly nothing until an SnnWeights message arrives. `--weights FILE` overrides it.
  std::string weights_file;
  // The model the service runs. A weights file or SnnWeights message whose model.* metadata or
  // tensor shapes differ is rejected; a file without metadata (e.g. from torch) is read with it.
  snn::SnnModelConfig model;
  // Accepted SnnWeights sets kept for episodes that name their version (EpisodeRequest.
  // snn_weights_version): with N workers, episodes in flight fly up to N different versions.
  std::uint32_t weights_kept = 8;

  template <class V>
  void visit(V& v) {
    v("weights_file", weights_file);
    v("model", model);
    v("weights_kept", weights_kept);
  }
  void validate(const config::Checker& at) const;
};

}  // namespace spikeservo::snn_inference
