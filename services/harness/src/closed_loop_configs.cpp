#include "spikeservo/harness/closed_loop_configs.hpp"

#include "spikeservo/common/config.hpp"

#include <fmt/format.h>

#include <stdexcept>

namespace spikeservo::harness {

ClosedLoopConfigs ClosedLoopConfigs::load(const std::filesystem::path& dir,
                                          const std::map<std::string, std::vector<std::string>>& overrides) {
  static const std::vector<std::string> kNone;
  for (const auto& [service, list] : overrides) {
    if (service != "physics" && service != "expert" && service != "camera" && service != "snn_inference") {
      throw config::ConfigError(fmt::format("'{}' is not a service of a worker set (physics, expert, camera, "
                                            "snn_inference)",
                                            service));
    }
  }
  const auto of = [&](const std::string& service) -> const std::vector<std::string>& {
    const auto it = overrides.find(service);
    return it == overrides.end() ? kNone : it->second;
  };
  ClosedLoopConfigs c;
  c.physics = config::load_file<physics::PhysicsConfig>(dir / "physics.yaml", of("physics"));
  c.expert = config::load_file<expert::ExpertConfig>(dir / "expert.yaml", of("expert"));
  c.camera = config::load_file<camera::CameraConfig>(dir / "camera.yaml", of("camera"));
  c.inference = config::load_file<snn_inference::SnnInferenceConfig>(dir / "snn_inference.yaml", of("snn_inference"));
  return c;
}

std::map<std::string, std::vector<std::string>> parse_service_sets(const std::vector<std::string>& items) {
  std::map<std::string, std::vector<std::string>> out;
  for (const std::string& o : items) {
    const auto colon = o.find(':');
    if (colon == std::string::npos || colon == 0) {
      throw std::invalid_argument(fmt::format("a service override takes SERVICE:KEY=VALUE (e.g. camera:fps=50), not '{}'", o));
    }
    out[o.substr(0, colon)].push_back(o.substr(colon + 1));
  }
  return out;
}

}  // namespace spikeservo::harness
