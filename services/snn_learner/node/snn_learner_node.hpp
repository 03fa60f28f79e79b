#pragma once

#include "spikeservo/common/service_options.hpp"
#include "spikeservo/snn_learner/learner_config.hpp"

#include <cstdint>
#include <optional>
#include <string>

namespace spikeservo::learner {

struct LearnerRunOptions {
  bool resume = false;
  std::string run_dir;                  // overrides the config's run_dir when set
  std::optional<std::uint32_t> episodes;  // overrides the config's episodes
  std::optional<double> dagger_beta;      // overrides dagger.beta
  std::optional<std::uint32_t> workers;   // overrides workers
};

int run_learner_node(const ServiceOptions& options, const LearnerRunOptions& run);

}  // namespace spikeservo::learner
