#include "spikeservo/common/process_tuning.hpp"

#include <malloc.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>

#include <fmt/format.h>

namespace spikeservo {
namespace {

std::vector<int> thread_ids(int pid) {
  std::vector<int> tids;
  std::error_code ec;
  const std::filesystem::path dir = pid == 0 ? "/proc/self/task" : fmt::format("/proc/{}/task", pid);
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    tids.push_back(std::stoi(entry.path().filename().string()));
  }
  return tids;
}

}  // namespace

void keep_heap_resident() {
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
}

std::string lower_process_priority(int niceness) {
  if (niceness < 0 || niceness > 19) return fmt::format("niceness {} is outside [0, 19]", niceness);
  // On Linux PRIO_PROCESS with a thread id means that one thread (setpriority(2), BUGS).
  for (const int tid : thread_ids(0)) {
    errno = 0;
    const int current = getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
    if (current == -1 && errno != 0) continue;  // the thread ended meanwhile
    if (current >= niceness) continue;
    if (setpriority(PRIO_PROCESS, static_cast<id_t>(tid), niceness) != 0 && errno != ESRCH) {
      return fmt::format("cannot set thread {}'s niceness to {}: {}", tid, niceness, std::strerror(errno));
    }
  }
  return "";
}

std::vector<int> thread_niceness(int pid) {
  std::vector<int> out;
  for (const int tid : thread_ids(pid)) {
    errno = 0;
    const int n = getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
    if (n == -1 && errno != 0) continue;  // the thread ended meanwhile
    out.push_back(n);
  }
  return out;
}

}  // namespace spikeservo
