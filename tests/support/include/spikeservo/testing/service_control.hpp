#pragma once
// Fault tests: (re)starting services of a running ServiceSet, processes the test starts in the
// background (killed on every path out of the test), and reading the files services write.

#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/subprocess.hpp"
#include "spikeservo/testing/temp_dir.hpp"

#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace spikeservo::testing {

inline std::string bin_path(const std::string& name) { return shell_quote((ServiceSet::build_dir() / "bin" / name).string()); }

// deploy/up.sh for `services` of a running set (ServiceSet::up), with a 40 s readiness timeout.
inline CommandResult start_services(const ServiceSet& set, const std::vector<std::string>& services,
                                    const std::map<std::string, std::string>& args = {}) {
  return set.up(services, args, "--timeout 40");
}

// Running, not just present: a killed service whose parent (up.sh's nohup, now reparented) has
// not reaped it yet is a zombie that kill(pid, 0) still finds. The state is the field after the
// parenthesised command name in /proc/<pid>/stat.
inline bool alive(pid_t pid) {
  if (pid <= 0 || kill(pid, 0) != 0) return false;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  const std::string line((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const auto close = line.rfind(')');
  if (close == std::string::npos || close + 2 >= line.size()) return true;  // no /proc: trust kill()
  const char state = line[close + 2];
  return state != 'Z' && state != 'X';
}

// Waits until `pid` (not a child of this process) is gone.
inline bool wait_gone(pid_t pid, std::chrono::milliseconds timeout = std::chrono::milliseconds(10000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (alive(pid) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return !alive(pid);
}

// SIGKILL, then waits until the process is gone.
inline bool sigkill(pid_t pid) { return kill(pid, SIGKILL) == 0 && wait_gone(pid); }

// A shell command run in the background in a process group of its own, with stdout and stderr
// to files. The destructor SIGKILLs the group if it is still running, so nothing outlives the test.
class BackgroundProcess {
 public:
  BackgroundProcess(const std::string& command, const std::filesystem::path& out, const std::filesystem::path& err)
      : out_(out), err_(err) {
    pid_ = fork();
    if (pid_ == 0) {
      setpgid(0, 0);
      const std::string full = "exec >" + shell_quote(out.string()) + " 2>" + shell_quote(err.string()) +
                               " </dev/null; " + command;
      execl("/bin/sh", "sh", "-c", full.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    if (pid_ > 0) setpgid(pid_, pid_);
  }
  ~BackgroundProcess() {
    if (!reaped_ && pid_ > 0) {
      kill(-pid_, SIGKILL);
      int status = 0;
      waitpid(pid_, &status, 0);
    }
  }
  BackgroundProcess(const BackgroundProcess&) = delete;
  BackgroundProcess& operator=(const BackgroundProcess&) = delete;

  [[nodiscard]] pid_t pid() const { return pid_; }
  [[nodiscard]] bool running() {
    if (reaped_) return false;
    int status = 0;
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) record(status);
    return !reaped_;
  }
  // Waits for the exit; returns the exit code (128 + signal), or -1 after the timeout.
  int wait(std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (running() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return reaped_ ? exit_code_ : -1;
  }
  // SIGKILL to the whole group, reaped.
  void kill_now() {
    if (reaped_) return;
    kill(-pid_, SIGKILL);
    int status = 0;
    if (waitpid(pid_, &status, 0) == pid_) record(status);
  }
  [[nodiscard]] std::string out() const { return read_text(out_); }
  [[nodiscard]] std::string err() const { return read_text(err_); }

  static std::string read_text(const std::filesystem::path& p) {
    std::ifstream in(p);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }

 private:
  void record(int status) {
    reaped_ = true;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  pid_t pid_ = -1;
  bool reaped_ = false;
  int exit_code_ = -1;
  std::filesystem::path out_, err_;
};

// One JSON value per line; a line being written (not yet parseable) is skipped.
inline std::vector<nlohmann::json> read_jsonl(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<nlohmann::json> out;
  for (std::string l; std::getline(in, l);) {
    auto j = nlohmann::json::parse(l, nullptr, false);
    if (!j.is_discarded()) out.push_back(std::move(j));
  }
  return out;
}

inline std::vector<std::uint8_t> read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void write_bytes(const std::filesystem::path& p, const std::vector<std::uint8_t>& b) {
  std::ofstream(p, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

}  // namespace spikeservo::testing
