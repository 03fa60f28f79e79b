#pragma once
// Command-line options every service shares, and the config loading they drive. CLI11 flags
// override the YAML file: --config picks the file, --set key.path=value overrides single keys.

#include "spikeservo/common/config.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/common/world_config.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace spikeservo {

struct ServiceOptions {
  std::string node;                       // service name, also the default config file stem
  std::filesystem::path config_file;      // default: <config_dir>/<node>.yaml
  std::filesystem::path world_file;       // default: <config_dir>/world.yaml
  std::vector<std::string> overrides;     // --set, applied to the service config
  std::vector<std::string> world_overrides;  // --world-set, applied to the world config
  std::optional<int> domain_id;           // --domain; else SPIKESERVO_DOMAIN / ROS_DOMAIN_ID / 0
  std::string dds_profile;                // --dds-profile; else SPIKESERVO_DDS_PROFILE / spikeservo_local
  std::optional<std::string> ns;          // --namespace; else SPIKESERVO_NAMESPACE / none (a worker's, worker_namespace.hpp)
  std::string log_level = "info";
  bool print_config = false;

  template <config::Visitable T>
  [[nodiscard]] T load_config() const {
    return config::load_file<T>(config_file, overrides);
  }
  [[nodiscard]] WorldConfig load_world() const { return config::load_file<WorldConfig>(world_file, world_overrides); }

  // With --print-config: prints `cfg` as YAML and returns true (the caller then exits).
  template <config::Visitable T>
  bool print_config_if_requested(const T& cfg) const {
    if (print_config) std::fputs((config::to_yaml_string(cfg) + "\n").c_str(), stdout);
    return print_config;
  }
};

// Registers the shared flags on `app`; defaults are resolved for `node`.
void add_service_options(CLI::App& app, ServiceOptions& options, const std::string& node);

// Domain id: the flag, else SPIKESERVO_DOMAIN, else ROS_DOMAIN_ID, else 0. Throws
// std::invalid_argument for a value that is not a whole number in [0, 232].
int resolve_domain_id(std::optional<int> flag);
// Participant profile: the flag, else SPIKESERVO_DDS_PROFILE, else "spikeservo_local".
std::string resolve_dds_profile(const std::string& flag);
// Worker namespace: the flag, else SPIKESERVO_NAMESPACE, else none. Throws config::ConfigError
// naming --namespace or the variable for a malformed one.
std::string resolve_namespace(const std::optional<std::string>& flag);

// Runs a service body with uniform error reporting: config errors exit 2, runtime errors 1,
// each with one clear line on stderr.
int run_main(const std::function<int()>& body);

}  // namespace spikeservo
