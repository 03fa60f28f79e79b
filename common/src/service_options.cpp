#include "spikeservo/common/service_options.hpp"

#include "spikeservo/common/worker_namespace.hpp"

#include <spdlog/spdlog.h>

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace spikeservo {

void add_service_options(CLI::App& app, ServiceOptions& o, const std::string& node) {
  o.node = node;
  o.config_file = config_dir() / (node + ".yaml");
  o.world_file = config_dir() / "world.yaml";
  app.add_option("--config", o.config_file, "service config file (YAML)")->capture_default_str();
  app.add_option("--world", o.world_file, "world description (YAML)")->capture_default_str();
  app.add_option("--set", o.overrides, "override a config key, e.g. --set lockstep.command_deadline_s=0.05");
  app.add_option("--world-set", o.world_overrides, "override a world key, e.g. --world-set task.target_W=[2,0,1]");
  app.add_option("--domain", o.domain_id, "DDS domain id (default: SPIKESERVO_DOMAIN, ROS_DOMAIN_ID, 0)");
  app.add_option("--dds-profile", o.dds_profile, "participant profile in the DDS XML (default: spikeservo_local)");
  app.add_option("--namespace", o.ns, "worker namespace: rt/<ns>/spikeservo/... (default: SPIKESERVO_NAMESPACE, none)");
  app.add_option("--log-level", o.log_level, "trace|debug|info|warn|error")->capture_default_str();
  app.add_flag("--print-config", o.print_config, "print the effective config and exit");
}

int resolve_domain_id(std::optional<int> flag) {
  auto check = [](long long v, const std::string& from) {
    if (v < 0 || v > 232) throw std::invalid_argument(from + ": DDS domain id must be in [0, 232]");
    return static_cast<int>(v);
  };
  if (flag) return check(*flag, "--domain");
  for (const char* name : {"SPIKESERVO_DOMAIN", "ROS_DOMAIN_ID"}) {
    const char* text = std::getenv(name);
    if (text == nullptr || *text == '\0') continue;
    long long v = 0;
    const std::string_view sv(text);
    const auto [end, ec] = std::from_chars(sv.data(), sv.data() + sv.size(), v);
    if (ec != std::errc{} || end != sv.data() + sv.size()) {
      throw std::invalid_argument(std::string(name) + "='" + text + "' is not a whole number");
    }
    return check(v, name);
  }
  return 0;
}

std::string resolve_dds_profile(const std::string& flag) {
  if (!flag.empty()) return flag;
  const char* env = std::getenv("SPIKESERVO_DDS_PROFILE");
  return (env != nullptr && *env != '\0') ? std::string(env) : std::string("spikeservo_local");
}

std::string resolve_namespace(const std::optional<std::string>& flag) {
  std::string from = "--namespace";
  std::string ns;
  if (flag) {
    ns = *flag;
  } else if (const char* env = std::getenv("SPIKESERVO_NAMESPACE"); env != nullptr) {
    from = "SPIKESERVO_NAMESPACE";
    ns = env;
  }
  if (const auto why = namespace_problem(ns)) throw std::invalid_argument(from + ": " + *why);
  return ns;
}

int run_main(const std::function<int()>& body) {
  try {
    return body();
  } catch (const config::ConfigError& e) {
    std::fprintf(stderr, "config error: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fatal: %s\n", e.what());
    return 1;
  }
}

}  // namespace spikeservo
