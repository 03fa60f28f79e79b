#include "spikeservo/dds/shutdown_signal.hpp"
#include "spikeservo/dds/wait_set.hpp"

#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>

namespace spikeservo::dds {
namespace {

using namespace std::chrono_literals;

TEST(ShutdownSignalTest, SigtermWakesAWaitSetThroughTheGuardCondition) {
  ShutdownSignal shutdown;
  WaitSet ws;
  ws.attach(shutdown.guard());
  EXPECT_FALSE(ws.wait(10ms));
  EXPECT_FALSE(shutdown.requested());
  ASSERT_EQ(kill(getpid(), SIGTERM), 0);  // blocked in this thread: delivered to the sigwait thread
  EXPECT_TRUE(ws.wait(5s));
  EXPECT_TRUE(shutdown.requested());
  EXPECT_EQ(shutdown.signal_number(), SIGTERM);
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
