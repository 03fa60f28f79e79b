#pragma once

#include <set>
#include <string>

namespace spikeservo::testing {

// Names of Fast DDS files in /dev/shm (fastrtps_*, sem.fastrtps_*, fast_datasharing_*).
std::set<std::string> fastdds_shm_files();

}  // namespace spikeservo::testing
