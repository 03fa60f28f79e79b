#include "spikeservo/testing/shm_files.hpp"

#include <filesystem>

namespace spikeservo::testing {

std::set<std::string> fastdds_shm_files() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with("fastrtps_") || name.starts_with("sem.fastrtps_") || name.starts_with("fast_datasharing")) {
      out.insert(name);
    }
  }
  return out;
}

}  // namespace spikeservo::testing
