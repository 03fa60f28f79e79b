// deploy/down.sh removes only its own set's shared memory. Three sets of real binaries, each on a
// DDS domain of its own: one that keeps running, one whose process was SIGKILLed and left its
// files behind (another user's crash, say), and the set under test, brought down after a clean
// run and, started again, after a SIGKILL of every service.

#include "spikeservo/testing/service_control.hpp"
#include "spikeservo/testing/service_set.hpp"
#include "spikeservo/testing/shm_files.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

namespace spikeservo {
namespace {

using testing::ServiceSet;

const std::vector<std::string> kServices{"physics", "expert"};

// The files each service of `set` owns: its segments and listening ports with their lock files.
std::set<std::string> owned_by(const ServiceSet& set, const std::vector<std::string>& services) {
  std::set<std::string> out;
  for (const auto& s : services) out.merge(testing::fastdds_shm_files_owned_by(set.pid(s)));
  return out;
}

void expect_all_there(const std::set<std::string>& files, const char* whose) {
  const auto there = testing::existing_shm_files(files);
  for (const auto& f : files) EXPECT_TRUE(there.contains(f)) << whose << ": /dev/shm/" << f << " was removed";
}

TEST(CleanupTest, DownRemovesOnlyItsOwnSetsSharedMemoryAfterACleanStopAndAfterASigkill) {
  ServiceSet running(kServices);
  ASSERT_TRUE(running.ok()) << running.up_result().err;
  const auto running_files = owned_by(running, kServices);
  ASSERT_FALSE(running_files.empty());

  // An orphan on a third domain: nobody maps it any more, but it is not this set's to remove.
  ServiceSet crashed({"physics"});
  ASSERT_TRUE(crashed.ok()) << crashed.up_result().err;
  const auto orphan_files = owned_by(crashed, {"physics"});
  ASSERT_FALSE(orphan_files.empty());
  ASSERT_TRUE(testing::sigkill(crashed.pid("physics")));
  expect_all_there(orphan_files, "the crashed set (before)");

  {
    ServiceSet set(kServices);
    ASSERT_TRUE(set.ok()) << set.up_result().err;
    ASSERT_EQ(set.cli("episode --steps 20 --seed 4").exit_code, 0);
    const auto files = owned_by(set, kServices);
    ASSERT_FALSE(files.empty());
    ASSERT_EQ(set.down().exit_code, 0);
    EXPECT_TRUE(testing::existing_shm_files(files).empty()) << "a clean stop releases everything";
    expect_all_there(running_files, "the running set (after a clean down)");
    expect_all_there(orphan_files, "the crashed set (after a clean down)");
  }
  {
    // Every service SIGKILLed before down.sh: only down.sh can clean up.
    ServiceSet set(kServices);
    ASSERT_TRUE(set.ok()) << set.up_result().err;
    const auto files = owned_by(set, kServices);
    ASSERT_FALSE(files.empty());
    for (const auto& s : kServices) ASSERT_TRUE(testing::sigkill(set.pid(s))) << s;
    ASSERT_FALSE(testing::existing_shm_files(files).empty()) << "a SIGKILL leaves files behind";
    const auto down = set.down();
    ASSERT_EQ(down.exit_code, 0) << down.err;
    for (const auto& f : testing::existing_shm_files(files)) ADD_FAILURE() << "left behind: /dev/shm/" << f;
    expect_all_there(running_files, "the running set (after down following a SIGKILL)");
    expect_all_there(orphan_files, "the crashed set (after down following a SIGKILL)");
  }

  // The running set still flies, and the crashed set's own down.sh removes its orphans.
  const auto ep = running.cli("episode --steps 20 --seed 5");
  EXPECT_EQ(ep.exit_code, 0) << ep.out << ep.err;
  ASSERT_EQ(crashed.down().exit_code, 0);
  for (const auto& f : testing::existing_shm_files(orphan_files)) ADD_FAILURE() << "the crashed set's down left /dev/shm/" << f;
}

}  // namespace
}  // namespace spikeservo
