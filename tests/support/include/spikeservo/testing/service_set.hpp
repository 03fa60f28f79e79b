#pragma once
// Real service binaries for one multi-process test, started with deploy/up.sh on a domain of
// their own and stopped with deploy/down.sh on every path out of the test (destructor). The
// services also get SPIKESERVO_EXIT_WITH_PID=<this test>, so they stop by themselves even if the
// test process is killed.

#include "spikeservo/testing/domain_lease.hpp"
#include "spikeservo/testing/subprocess.hpp"

#include <sys/types.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace spikeservo::testing {

class ServiceSet {
 public:
  // `args` holds extra command-line arguments per service, e.g. {"physics", "--set a=b"}.
  // `env` is extra environment for the services and for cli() (e.g. SPIKESERVO_DDS_PROFILE).
  // `up_options` go to up.sh (e.g. "--hosts FILE").
  explicit ServiceSet(std::vector<std::string> services, std::map<std::string, std::string> args = {},
                      std::map<std::string, std::string> env = {}, const std::string& up_options = "");
  ~ServiceSet();
  ServiceSet(const ServiceSet&) = delete;
  ServiceSet& operator=(const ServiceSet&) = delete;

  [[nodiscard]] int domain() const { return lease_.id(); }
  [[nodiscard]] bool ok() const { return up_.exit_code == 0; }
  [[nodiscard]] const CommandResult& up_result() const { return up_; }
  [[nodiscard]] const std::filesystem::path& run_dir() const { return run_dir_; }
  [[nodiscard]] pid_t pid(const std::string& service) const;
  [[nodiscard]] std::string log(const std::string& service) const;
  // Runs the operator CLI against this service set: `spikeservo <args>`. The CLI's own waits
  // (connect, ack, start: 5 s each by default, sized for an operator at an idle machine) are 30 s
  // here, because the suite shares two cores; a --set in `args` still wins.
  [[nodiscard]] CommandResult cli(const std::string& args, std::chrono::seconds timeout = std::chrono::seconds(120)) const;
  // deploy/up.sh for `services` into this set's run dir, with `args` as for the constructor: starts
  // what is not running (a restart after a kill) and returns once they are connected.
  [[nodiscard]] CommandResult up(const std::vector<std::string>& services,
                                 const std::map<std::string, std::string>& args = {},
                                 const std::string& up_options = "") const;
  // "SPIKESERVO_DOMAIN=... " and the rest of the environment the services and cli() run with, as
  // a shell prefix for other commands run against this set (e.g. a learner).
  [[nodiscard]] std::string env_prefix() const;
  // Stops the services now (the destructor then has nothing left to do).
  CommandResult down();

  static std::filesystem::path source_dir();
  static std::filesystem::path build_dir();

 private:
  DomainLease lease_;
  std::map<std::string, std::string> env_;
  std::filesystem::path run_dir_;
  CommandResult up_;
  bool stopped_ = false;
};

}  // namespace spikeservo::testing
