#pragma once
// The configs of the services a worker set runs (physics, expert, camera, snn_inference), loaded
// from the files and overrides the services themselves use, so that an in-process run flies what
// a multi-process set started from the same config directory flies.

#include "spikeservo/camera/camera_config.hpp"
#include "spikeservo/expert/expert_config.hpp"
#include "spikeservo/physics/physics_config.hpp"
#include "spikeservo/snn_inference/snn_inference_config.hpp"

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace spikeservo::harness {

struct ClosedLoopConfigs {
  physics::PhysicsConfig physics;
  expert::ExpertConfig expert;
  camera::CameraConfig camera;
  snn_inference::SnnInferenceConfig inference;

  // dir/physics.yaml, dir/expert.yaml, dir/camera.yaml, dir/snn_inference.yaml, each with the
  // overrides ("key.path=value", as a service's --set) listed under its service name. Throws
  // config::ConfigError for a bad file or override, and for an override of a service that is
  // none of those four.
  static ClosedLoopConfigs load(const std::filesystem::path& dir,
                                const std::map<std::string, std::vector<std::string>>& overrides = {});
};

// "camera:noise.pixel_std=0.5" -> {"camera": ["noise.pixel_std=0.5"]}: the SERVICE:KEY=VALUE
// items of `--service-set` (and of the Python module's `set=`). An item without "SERVICE:" is a
// std::invalid_argument naming it.
std::map<std::string, std::vector<std::string>> parse_service_sets(const std::vector<std::string>& items);

}  // namespace spikeservo::harness
