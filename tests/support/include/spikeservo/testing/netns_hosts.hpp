#pragma once
// Network namespaces that stand in for hosts in multi-host tests (deploy/netns.sh): h1 .. hN,
// host i at 10.231.0.i, joined by veth links to a bridge of their own and reaching nothing else.
// Named after this test process and deleted on every path out of it; sets left by test processes
// that were killed (a ctest timeout) are removed first, as their pid no longer exists.

#include "spikeservo/testing/subprocess.hpp"

#include <filesystem>
#include <map>
#include <string>

namespace spikeservo::testing {

class NetnsHosts {
 public:
  explicit NetnsHosts(int count = 3);
  ~NetnsHosts();
  NetnsHosts(const NetnsHosts&) = delete;
  NetnsHosts& operator=(const NetnsHosts&) = delete;

  [[nodiscard]] const CommandResult& up_result() const { return up_; }
  [[nodiscard]] int count() const { return count_; }
  // The namespace prefix: host "h2" is namespace "<prefix>-h2".
  [[nodiscard]] const std::string& prefix() const { return prefix_; }
  [[nodiscard]] std::string ns(const std::string& host) const { return prefix_ + "-" + host; }
  // A shell prefix that runs a command on `host`: "ip netns exec <ns> ".
  [[nodiscard]] std::string on(const std::string& host) const { return "ip netns exec " + ns(host) + " "; }
  // Host i's address (deploy/netns.sh numbers them from 1).
  [[nodiscard]] static std::string address(int i) { return "10.231.0." + std::to_string(i); }
  // Empty when every host has only `lo` and its veth link and only its own subnet's route (nothing
  // but the other hosts is reachable); else what differs.
  [[nodiscard]] std::string isolation_problems() const;

 private:
  int count_;
  std::string prefix_;
  CommandResult up_;
};

// A hosts file of deploy/multihost/ (NAME=value lines) with its namespaces renamed from
// "spikeservo-hN" to `hosts`' and `extra` lines appended (later assignments win when up.sh
// sources it), written to `out`. Returns its variables, as the services and the CLI see them.
std::map<std::string, std::string> write_hosts_file(const std::filesystem::path& shipped, const NetnsHosts& hosts,
                                                    const std::filesystem::path& out, const std::string& extra = "");

// The network namespace process `pid` runs in ("" for this machine's own network).
std::string netns_of(int pid);

}  // namespace spikeservo::testing
