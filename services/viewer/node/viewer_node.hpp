#pragma once
// Wires the viewer to DDS: reads every worker namespace's topics (a namespace appears when its
// physics reports NodeStatus), hands them to ViewerHub, and with --allow-control turns a client's
// published SourceSelect into the same request `spikeservo select` makes.

#include "spikeservo/common/service_options.hpp"

namespace spikeservo::viewer {

struct ViewerOptions {
  ServiceOptions service;
  bool allow_control = false;  // --allow-control: accept SourceSelect from clients
};

int run_viewer_node(const ViewerOptions& options);

}  // namespace spikeservo::viewer
