#include "spikeservo/common/process_tuning.hpp"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>

namespace spikeservo {
namespace {

// Runs `body` in a child process, which returns 0 when its checks held; the test process keeps
// its own niceness (without CAP_SYS_NICE it could never lower it again). -1: fork failed.
template <class F>
int in_child(F body) {
  const pid_t pid = fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    int code = 101;
    try {
      code = body();
    } catch (...) {  // never back into gtest in the child
    }
    _exit(code);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return -2;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 100;
}

bool all_equal(const std::vector<int>& v, int n) {
  return !v.empty() && std::all_of(v.begin(), v.end(), [n](int x) { return x == n; });
}

// This test process may already run niced (under `nice ctest`): the levels below start above it.
int own_niceness() { return getpriority(PRIO_PROCESS, 0); }

TEST(ProcessTuningTest, NicenessReachesEveryThreadAlreadyRunning) {
  const int target = std::min(own_niceness() + 3, 19);
  const int code = in_child([target] {
    std::atomic<bool> stop{false};
    std::thread running([&] {
      while (!stop) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    });
    const bool done = lower_process_priority(target).empty();
    const auto all = thread_niceness(0);
    stop = true;
    running.join();
    if (!done) return 1;
    if (all.size() < 2) return 2;  // this thread and `running`
    return all_equal(all, target) ? 0 : 3;
  });
  EXPECT_EQ(code, 0) << "1: refused, 2: threads not listed, 3: a thread kept another niceness";
}

TEST(ProcessTuningTest, AThreadStartedLaterInheritsTheNiceness) {
  const int target = std::min(own_niceness() + 2, 19);
  const int code = in_child([target] {
    if (!lower_process_priority(target).empty()) return 1;
    std::atomic<bool> inherited{false};
    std::thread later([&] { inherited = getpriority(PRIO_PROCESS, 0) == target && all_equal(thread_niceness(0), target); });
    later.join();
    return inherited ? 0 : 2;
  });
  EXPECT_EQ(code, 0);
}

TEST(ProcessTuningTest, AThreadAlreadyNicerKeepsItsOwnNiceness) {
  const int low = std::min(own_niceness() + 2, 18);
  const int code = in_child([low] {
    if (setpriority(PRIO_PROCESS, 0, low + 1) != 0) return 1;  // this thread, nicer than asked
    if (!lower_process_priority(low).empty()) return 2;
    return getpriority(PRIO_PROCESS, 0) == low + 1 ? 0 : 3;
  });
  EXPECT_EQ(code, 0) << "1: setup, 2: refused, 3: lowered to the asked niceness";
}

TEST(ProcessTuningTest, ASessionLeaderLowersItsAutogroupAndAnotherProcessLeavesItsSessionsAlone) {
  if (!autogroup_niceness(0)) GTEST_SKIP() << "this kernel groups no sessions (sched_autogroup_enabled)";
  const int before = *autogroup_niceness(0);
  const int target = std::clamp(before + 4, 1, 19);
  const int leader = in_child([target] {
    if (setsid() < 0) return 1;  // a session, and so an autogroup, of its own
    if (!lower_process_priority(target).empty()) return 2;
    return autogroup_niceness(0) == target ? 0 : 3;
  });
  EXPECT_EQ(leader, 0) << "1: setsid, 2: refused, 3: the autogroup kept its niceness";
  const int member = in_child([target] { return lower_process_priority(target).empty() ? 0 : 2; });
  EXPECT_EQ(member, 0);
  EXPECT_EQ(autogroup_niceness(0), before) << "a process that leads no session changed its session's autogroup";
}

TEST(ProcessTuningTest, ANicenessOutsideZeroToNineteenIsRefusedAndNothingChanges) {
  const auto before = thread_niceness(0);
  EXPECT_NE(lower_process_priority(20).find("outside [0, 19]"), std::string::npos);
  EXPECT_NE(lower_process_priority(-1).find("outside [0, 19]"), std::string::npos);
  EXPECT_EQ(thread_niceness(0), before);
}

TEST(ProcessTuningTest, AnotherProcesssThreadsAreReadAndAnEndedOneGivesNone) {
  EXPECT_FALSE(thread_niceness(getpid()).empty());
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) _exit(0);
  ASSERT_EQ(waitpid(pid, nullptr, 0), pid);
  EXPECT_TRUE(thread_niceness(pid).empty());
}

}  // namespace
}  // namespace spikeservo
