#pragma once
// The live viewer (deploy/config/viewer.yaml): where it listens and how much it sends.

#include "spikeservo/common/config.hpp"

#include <cstdint>
#include <string>

namespace spikeservo::viewer {

struct ViewerConfig {
  // 127.0.0.1: only this machine's browsers. Another address exposes the live flight and, with
  // --allow-control, the source switch to that network (docs/viewer.md, docs/security.md).
  std::string address = "127.0.0.1";
  int port = 8765;                    // foxglove_bridge's default port
  double image_rate_hz = 10.0;        // camera frames sent per wall-clock second, at most
  double stream_rate_hz = 30.0;       // per-step topics (state, command, ...) per channel and second, at most
  double scene_rate_hz = 10.0;        // 3-D scene updates per namespace and second, at most
  int jpeg_quality = 80;              // of the camera image sent as foxglove.CompressedImage [1, 100]
  // Camera pixels per sent pixel, per axis [1, 8]: the camera's 640 x 480 goes out as 320 x 240,
  // which costs the lockstep about half what full frames do (docs/viewer.md). 1: as published.
  int image_downsample = 2;
  int max_trajectory_points = 2000;   // the flown path drawn in the scene; older points are thinned
  double trajectory_spacing_m = 0.005;  // a new path point only this far from the last [m]
  int max_client_backlog_kib = 4096;  // a client with more unsent data misses frames instead [KiB]
  // The per-step topics' writers send the viewer about twice the rate it sends on and drop the
  // rest before sending (spikeservo/dds/throttle_filter.hpp); false: every sample is delivered and
  // thinned here (what a lockstep pays then is in docs/benchmarks.md).
  bool throttle_at_source = true;
  // The viewer's least scheduling niceness [0, 19], on all its threads and, when it leads its own
  // session (deploy/up.sh), its autogroup: on CPUs the lockstep's services keep busy, they get the
  // larger share (docs/viewer.md). 0: as started.
  int niceness = 10;

  template <class V>
  void visit(V& v) {
    v("address", address);
    v("port", port);
    v("image_rate_hz", image_rate_hz);
    v("stream_rate_hz", stream_rate_hz);
    v("scene_rate_hz", scene_rate_hz);
    v("jpeg_quality", jpeg_quality);
    v("image_downsample", image_downsample);
    v("max_trajectory_points", max_trajectory_points);
    v("trajectory_spacing_m", trajectory_spacing_m);
    v("max_client_backlog_kib", max_client_backlog_kib);
    v("throttle_at_source", throttle_at_source);
    v("niceness", niceness);
  }
  void validate(const config::Checker& at) const {
    at.require(!address.empty(), "address", "must name an IP address to listen on");
    at.in_range("port", port, 0, 65535);
    at.in_range("image_rate_hz", image_rate_hz, 0.0, 100.0);
    at.in_range("stream_rate_hz", stream_rate_hz, 0.1, 1000.0);
    at.in_range("scene_rate_hz", scene_rate_hz, 0.1, 100.0);
    at.in_range("jpeg_quality", jpeg_quality, 1, 100);
    at.in_range("image_downsample", image_downsample, 1, 8);
    at.in_range("max_trajectory_points", max_trajectory_points, 2, 1000000);
    at.non_negative("trajectory_spacing_m", trajectory_spacing_m);
    at.in_range("max_client_backlog_kib", max_client_backlog_kib, 16, 1 << 20);
    at.in_range("niceness", niceness, 0, 19);
  }
};

}  // namespace spikeservo::viewer
