#include "node/viewer_node.hpp"

int main(int argc, char** argv) {
  return spikeservo::run_main([&] {
    CLI::App app{"spikeservo viewer: the running system over the Foxglove WebSocket protocol (docs/viewer.md)"};
    spikeservo::viewer::ViewerOptions options;
    spikeservo::add_service_options(app, options.service, "viewer");
    app.add_flag("--allow-control", options.allow_control,
                 "let connected clients switch the command source (clientPublish of SourceSelect)");
    CLI11_PARSE(app, argc, argv);
    return spikeservo::viewer::run_viewer_node(options);
  });
}
