#pragma once

#include <set>
#include <string>

namespace spikeservo::testing {

// Names of Fast DDS files in /dev/shm (fastrtps_*, sem.fastrtps_*, fast_datasharing_*).
std::set<std::string> fastdds_shm_files();
// The Fast DDS /dev/shm files process `pid` has mapped (from /proc/<pid>/maps). Unlike a
// before/after listing of /dev/shm, this is not confused by other tests running in parallel.
std::set<std::string> fastdds_shm_files_mapped_by(int pid);
// The Fast DDS /dev/shm files process `pid` owns: the segments and listening ports whose lock
// file (<name>_el, or _sl for a shared multicast port) it holds open, plus those lock files.
std::set<std::string> fastdds_shm_files_owned_by(int pid);
// Which of `names` still exist in /dev/shm.
std::set<std::string> existing_shm_files(const std::set<std::string>& names);

}  // namespace spikeservo::testing
