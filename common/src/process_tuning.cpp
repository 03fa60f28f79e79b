#include "spikeservo/common/process_tuning.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <thread>

#include <fmt/format.h>

namespace spikeservo {
namespace {

std::vector<int> thread_ids(int pid) {
  std::vector<int> tids;
  std::error_code ec;
  const std::filesystem::path dir = pid == 0 ? "/proc/self/task" : fmt::format("/proc/{}/task", pid);
  // A process that ends while it is listed leaves a short or empty list, not an exception.
  for (std::filesystem::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    tids.push_back(std::stoi(it->path().filename().string()));
  }
  return tids;
}

// nullopt: the thread is gone (getpriority's -1 is also a valid niceness, so errno tells).
std::optional<int> niceness_of(int tid) {
  errno = 0;
  const int n = getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
  if (n == -1 && errno != 0) return std::nullopt;
  return n;
}

// With autogroups (sched(7)) the scheduler first shares the CPUs between sessions, by the
// autogroup's own niceness, and a thread's niceness only ranks it within its session. deploy/up.sh
// starts every service in a session of its own (setsid), so the viewer's threads alone would
// compete on equal terms with physics's. A session leader lowers its autogroup too; any other
// process would lower its whole terminal's, and leaves it.
std::string lower_own_autogroup(int niceness) {
  if (getsid(0) != getpid()) return "";
  const auto current = autogroup_niceness(0);
  if (!current || *current >= niceness) return "";  // no autogroups, or already nicer
  const std::string text = std::to_string(niceness);
  // The kernel takes one unprivileged autogroup change per 100 ms, machine-wide (EAGAIN
  // otherwise), so a service starting beside another one waits its turn.
  int err = 0;
  for (int attempt = 0; attempt < 10; ++attempt) {
    const int fd = ::open("/proc/self/autogroup", O_WRONLY | O_CLOEXEC);
    if (fd < 0) return fmt::format("cannot open /proc/self/autogroup: {}", std::strerror(errno));
    const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
    err = errno;
    ::close(fd);
    if (ok) return "";
    if (err != EAGAIN) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(110));
  }
  return fmt::format("cannot set this session's autogroup niceness to {}: {}", niceness, std::strerror(err));
}

}  // namespace

void keep_heap_resident() {
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
}

std::string lower_process_priority(int niceness) {
  if (niceness < 0 || niceness > 19) return fmt::format("niceness {} is outside [0, 19]", niceness);
  // On Linux PRIO_PROCESS with a thread id means that one thread (setpriority(2), BUGS). A thread
  // not yet lowered may start another meanwhile, so passes repeat until one changes nothing.
  for (bool changed = true; changed;) {
    changed = false;
    for (const int tid : thread_ids(0)) {
      const auto current = niceness_of(tid);
      if (!current || *current >= niceness) continue;
      if (setpriority(PRIO_PROCESS, static_cast<id_t>(tid), niceness) != 0) {
        if (errno == ESRCH) continue;  // it ended meanwhile
        return fmt::format("cannot set thread {}'s niceness to {}: {}", tid, niceness, std::strerror(errno));
      }
      changed = true;
    }
  }
  return lower_own_autogroup(niceness);
}

std::vector<int> thread_niceness(int pid) {
  std::vector<int> out;
  for (const int tid : thread_ids(pid)) {
    if (const auto n = niceness_of(tid)) out.push_back(*n);
  }
  return out;
}

std::optional<int> autogroup_niceness(int pid) {
  std::ifstream f(pid == 0 ? std::string("/proc/self/autogroup") : fmt::format("/proc/{}/autogroup", pid));
  std::string name, word;
  int n = 0;
  if (!(f >> name >> word >> n) || word != "nice") return std::nullopt;
  return n;
}

}  // namespace spikeservo
