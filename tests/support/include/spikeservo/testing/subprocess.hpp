#pragma once
// Runs a shell command from a test, capturing its output, with a hard timeout.

#include <chrono>
#include <string>

namespace spikeservo::testing {

struct CommandResult {
  int exit_code = -1;  // 128 + signal if it was killed; -1 if it could not start
  std::string out;     // standard output
  std::string err;     // standard error
  bool timed_out = false;
};

// Runs `/bin/sh -c command`. Kills it (SIGKILL to its process group) after `timeout`.
CommandResult run_command(const std::string& command, std::chrono::seconds timeout = std::chrono::seconds(120));

// Single-quotes `s` for the shell.
std::string shell_quote(const std::string& s);

}  // namespace spikeservo::testing
