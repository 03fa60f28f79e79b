#pragma once
// A DDS domain id reserved for one test process, so parallel ctest runs never cross-talk.
// Reservation is an flock() on /tmp/spikeservo-test-domain-<id>.lock, released on destruction
// (or by the kernel if the test dies).

namespace spikeservo::testing {

class DomainLease {
 public:
  static constexpr int kFirst = 100;
  static constexpr int kLast = 230;
  DomainLease();
  ~DomainLease();
  DomainLease(const DomainLease&) = delete;
  DomainLease& operator=(const DomainLease&) = delete;
  [[nodiscard]] int id() const { return id_; }

 private:
  int id_ = -1;
  int fd_ = -1;
};

}  // namespace spikeservo::testing
