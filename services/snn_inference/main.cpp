#include "node/snn_inference_node.hpp"

int main(int argc, char** argv) {
  return spikeservo::run_main([&] {
    CLI::App app{"spikeservo snn_inference: the spiking policy flying from Features"};
    spikeservo::ServiceOptions options;
    spikeservo::add_service_options(app, options, "snn_inference");
    std::string weights;
    app.add_option("--weights", weights, "safetensors weights file to fly at start (overrides weights_file)");
    CLI11_PARSE(app, argc, argv);
    return spikeservo::snn_inference::run_snn_inference_node(options, weights);
  });
}
