#pragma once
// Wires CameraPipeline to DDS: State in, Features (every step) and CameraImage (rate-limited) out.

#include "spikeservo/common/service_options.hpp"

namespace spikeservo::camera {

int run_camera_node(const ServiceOptions& options);

}  // namespace spikeservo::camera
