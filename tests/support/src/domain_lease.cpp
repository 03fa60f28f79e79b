#include "spikeservo/testing/domain_lease.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <stdexcept>
#include <string>

namespace spikeservo::testing {

DomainLease::DomainLease() {
  // Start at a pid-dependent id so concurrent tests rarely contend for the same lock file.
  const int span = kLast - kFirst + 1;
  const int start = static_cast<int>(getpid() % span);
  for (int i = 0; i < span; ++i) {
    const int id = kFirst + (start + i) % span;
    const std::string path = "/tmp/spikeservo-test-domain-" + std::to_string(id) + ".lock";
    const int fd = open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (flock(fd, LOCK_EX | LOCK_NB) == 0) {
      id_ = id;
      fd_ = fd;
      return;
    }
    close(fd);
  }
  throw std::runtime_error("no free DDS test domain id in [100, 230]");
}

DomainLease::~DomainLease() {
  if (fd_ >= 0) close(fd_);
}

}  // namespace spikeservo::testing
