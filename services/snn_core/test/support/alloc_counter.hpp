#pragma once
// Counts heap allocations in a scope, for tests that prove a hot path never allocates. Link the
// test binary with the spikeservo_alloc_counter object library: it interposes malloc & co.
// (forwarding to glibc's __libc_* entry points); operator new goes through malloc, so C++
// allocations are counted too. One counting scope at a time.

namespace spikeservo::testing {

class AllocationCounter {
 public:
  AllocationCounter();  // starts counting from zero
  ~AllocationCounter();
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  // Stops counting; the allocations seen since construction.
  long stop();
};

}  // namespace spikeservo::testing
