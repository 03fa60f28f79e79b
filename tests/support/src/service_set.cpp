#include "spikeservo/testing/service_set.hpp"

#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#ifndef SPIKESERVO_SOURCE_DIR
#error "SPIKESERVO_SOURCE_DIR must be defined"
#endif
#ifndef SPIKESERVO_BUILD_DIR
#error "SPIKESERVO_BUILD_DIR must be defined"
#endif

namespace spikeservo::testing {

std::filesystem::path ServiceSet::source_dir() { return SPIKESERVO_SOURCE_DIR; }
std::filesystem::path ServiceSet::build_dir() { return SPIKESERVO_BUILD_DIR; }

ServiceSet::ServiceSet(std::vector<std::string> services, std::map<std::string, std::string> args,
                       std::map<std::string, std::string> env, const std::string& up_options)
    : env_(std::move(env)) {
  char tmpl[] = "/tmp/spikeservo-test-run-XXXXXX";
  run_dir_ = mkdtemp(tmpl);
  up_ = up(services, args, up_options);
}

CommandResult ServiceSet::up(const std::vector<std::string>& services, const std::map<std::string, std::string>& args,
                             const std::string& up_options) const {
  std::string cmd = env_prefix();
  for (const auto& [svc, a] : args) {
    std::string upper = svc;
    for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    cmd += " SPIKESERVO_ARGS_" + upper + "=" + shell_quote(a);
  }
  // up.sh waits 20 s for readiness by default, an operator's figure; discovery on the suite's
  // shared two cores has taken longer, so a test waits 40 s unless it says otherwise.
  const bool own_timeout = up_options.find("--timeout") != std::string::npos;
  cmd += " bash " + shell_quote((source_dir() / "deploy" / "up.sh").string()) + (own_timeout ? " " : " --timeout 40 ") +
         up_options;
  for (const auto& s : services) cmd += " " + s;
  return run_command(cmd, std::chrono::seconds(90));
}

ServiceSet::~ServiceSet() {
  down();
  std::error_code ec;
  std::filesystem::remove_all(run_dir_, ec);
}

std::string ServiceSet::env_prefix() const {
  std::string prefix = "SPIKESERVO_DOMAIN=" + std::to_string(domain()) +
                       " SPIKESERVO_RUN_DIR=" + shell_quote(run_dir_.string()) +
                       " SPIKESERVO_BUILD_DIR=" + shell_quote(build_dir().string()) +
                       " SPIKESERVO_EXIT_WITH_PID=" + std::to_string(getpid());
  for (const auto& [name, value] : env_) prefix += " " + name + "=" + shell_quote(value);
  return prefix;
}

CommandResult ServiceSet::down() {
  if (stopped_) return {};
  stopped_ = true;
  return run_command(env_prefix() + " bash " + shell_quote((source_dir() / "deploy" / "down.sh").string()),
                     std::chrono::seconds(30));
}

pid_t ServiceSet::pid(const std::string& service) const {
  std::ifstream f(run_dir_ / (service + ".pid"));
  pid_t p = -1;
  f >> p;
  return p;
}

std::string ServiceSet::log(const std::string& service) const {
  std::ifstream f(run_dir_ / (service + ".log"));
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

CommandResult ServiceSet::cli(const std::string& args, std::chrono::seconds timeout) const {
  static constexpr const char* kPatientWaits =
      " --set connect_timeout_s=30 --set ack_timeout_s=30 --set start_timeout_s=30 ";
  return run_command(
      env_prefix() + " " + shell_quote((build_dir() / "bin" / "spikeservo").string()) + kPatientWaits + args, timeout);
}

}  // namespace spikeservo::testing
