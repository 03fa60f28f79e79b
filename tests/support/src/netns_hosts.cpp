#include "spikeservo/testing/netns_hosts.hpp"

#include "spikeservo/testing/service_set.hpp"

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>

namespace spikeservo::testing {

namespace {
using namespace std::chrono_literals;

std::string netns_script() { return shell_quote((ServiceSet::source_dir() / "deploy" / "netns.sh").string()); }
}  // namespace

NetnsHosts::NetnsHosts(int count) : count_(count), prefix_("ss" + std::to_string(getpid())) {
  const auto listed = run_command("ip netns list | sed -n 's/^ss\\([0-9][0-9]*\\)-.*/\\1/p' | sort -u");
  std::istringstream pids(listed.out);
  for (long pid = 0; pids >> pid;) {
    if (pid == getpid() || kill(static_cast<pid_t>(pid), 0) != 0) {
      (void)run_command("bash " + netns_script() + " down ss" + std::to_string(pid));
    }
  }
  std::string cmd = "bash " + netns_script() + " up " + prefix_;
  for (int i = 1; i <= count; ++i) cmd += " h" + std::to_string(i);
  up_ = run_command(cmd, 30s);
}

NetnsHosts::~NetnsHosts() { (void)run_command("bash " + netns_script() + " down " + prefix_, 30s); }

std::string NetnsHosts::isolation_problems() const {
  std::string problems;
  for (int i = 1; i <= count_; ++i) {
    const std::string n = ns("h" + std::to_string(i));
    const std::string routes = run_command("ip -n " + n + " -4 route show").out;
    const std::string want = "10.231.0.0/24 dev eth0 proto kernel scope link src " + address(i) + " \n";
    if (routes != want) problems += n + " routes: " + routes;
    const std::string links = run_command("ip -n " + n + " -o link show | awk -F'[:@]' '{print $2}' | tr -d ' '").out;
    if (links != "lo\neth0\n") problems += n + " links: " + links;
  }
  return problems;
}

std::map<std::string, std::string> write_hosts_file(const std::filesystem::path& shipped, const NetnsHosts& hosts,
                                                    const std::filesystem::path& out, const std::string& extra) {
  std::ifstream in(shipped);
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const std::string from = "spikeservo-h", to = hosts.prefix() + "-h";
  for (auto at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) s.replace(at, from.size(), to);
  s += extra;
  std::ofstream(out) << s;
  std::map<std::string, std::string> vars;
  std::istringstream lines(s);
  for (std::string line; std::getline(lines, line);) {
    const auto eq = line.find('=');
    if (line.empty() || line[0] == '#' || eq == std::string::npos) continue;
    vars[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return vars;
}

std::string netns_of(int pid) {
  if (pid <= 0) return "";
  const auto r = run_command("ip netns identify " + std::to_string(pid));
  return r.out.substr(0, r.out.find('\n'));
}

}  // namespace spikeservo::testing
