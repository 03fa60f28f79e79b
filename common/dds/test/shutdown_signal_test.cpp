#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/shutdown_signal.hpp"
#include "spikeservo/dds/wait_set.hpp"
#include "spikeservo/testing/domain_lease.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <spikeservo/msg/CommandPubSubTypes.h>

#include <chrono>
#include <cstdlib>

namespace spikeservo::dds {
namespace {

using namespace std::chrono_literals;

// As in a service: the signal thread exists before any DDS thread, then a process-directed
// SIGTERM must wake the WaitSet through the guard condition (and not kill the process).
// Runs in a fresh child process ("threadsafe" death-test style) so that no thread created by
// an earlier test can receive the signal.
void sigterm_wakes_the_wait_set() {
  ShutdownSignal shutdown;
  testing::DomainLease lease;
  ParticipantOptions o;
  o.domain_id = lease.id();
  Participant p(o);
  Reader<spikeservo::msg::CommandPubSubType> reader(p, "rt/test/command", "stream");
  WaitSet ws;
  ws.attach(shutdown.guard()).attach(reader.data_condition());
  if (ws.wait(10ms) || shutdown.requested()) std::exit(3);
  kill(getpid(), SIGTERM);
  if (!ws.wait(5s)) std::exit(4);
  std::exit(shutdown.requested() && shutdown.signal_number() == SIGTERM ? 0 : 5);
}

TEST(ShutdownSignalTest, SigtermWakesAWaitSetThroughTheGuardCondition) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(sigterm_wakes_the_wait_set(), ::testing::ExitedWithCode(0), "");
}

TEST(ShutdownSignalTest, ProgrammaticRequestAlsoWakesWaiters) {
  ShutdownSignal shutdown;
  WaitSet ws;
  ws.attach(shutdown.guard());
  shutdown.request();
  EXPECT_TRUE(ws.wait(1s));
  EXPECT_TRUE(shutdown.requested());
}

}  // namespace
}  // namespace spikeservo::dds
