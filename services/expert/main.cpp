#include "node/expert_node.hpp"

int main(int argc, char** argv) {
  return spikeservo::run_main([&] {
    CLI::App app{"spikeservo expert: privileged PID velocity commands from the true state"};
    spikeservo::ServiceOptions options;
    spikeservo::add_service_options(app, options, "expert");
    CLI11_PARSE(app, argc, argv);
    return spikeservo::expert::run_expert_node(options);
  });
}
