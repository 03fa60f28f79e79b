#include "spikeservo/dds/shutdown_signal.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <stdexcept>

namespace spikeservo::dds {

namespace {
sigset_t shutdown_set() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}
}  // namespace

ShutdownSignal::ShutdownSignal() {
  const sigset_t set = shutdown_set();
  if (pthread_sigmask(SIG_BLOCK, &set, nullptr) != 0) throw std::runtime_error("pthread_sigmask failed");
  thread_ = std::thread([this] { run(); });
}

ShutdownSignal::~ShutdownSignal() {
  stopping_.store(true);
  pthread_kill(thread_.native_handle(), SIGTERM);  // wakes sigwait(); stopping_ makes it a no-op
  thread_.join();
}

void ShutdownSignal::request(int signal_number) {
  int expected = 0;
  signal_.compare_exchange_strong(expected, signal_number);
  guard_.set_trigger_value(true);
}

void ShutdownSignal::run() {
  const sigset_t set = shutdown_set();
  for (;;) {
    int sig = 0;
    if (sigwait(&set, &sig) != 0) continue;
    if (stopping_.load()) return;
    if (requested()) {
      // Second signal: the operator insists. Skip cleanup rather than hang.
      static const char msg[] = "second signal: exiting immediately\n";
      (void)!write(STDERR_FILENO, msg, sizeof msg - 1);
      _exit(128 + sig);
    }
    request(sig);
  }
}

}  // namespace spikeservo::dds
