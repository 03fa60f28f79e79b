#include "node/physics_node.hpp"

int main(int argc, char** argv) {
  return spikeservo::run_main([&] {
    CLI::App app{"spikeservo physics: Bullet world and onboard controller, stepped over DDS"};
    spikeservo::ServiceOptions options;
    spikeservo::add_service_options(app, options, "physics");
    CLI11_PARSE(app, argc, argv);
    return spikeservo::physics::run_physics_node(options);
  });
}
