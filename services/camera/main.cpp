#include "node/camera_node.hpp"

int main(int argc, char** argv) {
  return spikeservo::run_main([&] {
    CLI::App app{"spikeservo camera: renders the onboard view and publishes the SNN's observation"};
    spikeservo::ServiceOptions options;
    spikeservo::add_service_options(app, options, "camera");
    CLI11_PARSE(app, argc, argv);
    return spikeservo::camera::run_camera_node(options);
  });
}
