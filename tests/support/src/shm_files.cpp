#include "spikeservo/testing/shm_files.hpp"

#include <filesystem>
#include <fstream>

namespace spikeservo::testing {

namespace {
bool is_fastdds(const std::string& name) {
  return name.starts_with("fastrtps_") || name.starts_with("sem.fastrtps_") || name.starts_with("fast_datasharing");
}
}  // namespace

std::set<std::string> fastdds_shm_files_mapped_by(int pid) {
  std::set<std::string> out;
  std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const auto at = line.find("/dev/shm/");
    if (at == std::string::npos) continue;
    std::string name = line.substr(at + 9);
    if (const auto sp = name.find(' '); sp != std::string::npos) name.resize(sp);
    if (is_fastdds(name)) out.insert(name);
  }
  return out;
}

std::set<std::string> fastdds_shm_files_owned_by(int pid) {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    const auto target = std::filesystem::read_symlink(e.path(), ec);
    if (ec) continue;
    const std::string t = target.string();
    if (!t.starts_with("/dev/shm/")) continue;
    const std::string name = t.substr(9);
    if (!is_fastdds(name)) continue;
    out.insert(name);
    if (name.ends_with("_el") || name.ends_with("_sl")) out.insert(name.substr(0, name.size() - 3));
  }
  return out;
}

std::set<std::string> existing_shm_files(const std::set<std::string>& names) {
  std::set<std::string> out;
  for (const auto& n : names) {
    if (std::filesystem::exists(std::filesystem::path("/dev/shm") / n)) out.insert(n);
  }
  return out;
}

std::set<std::string> fastdds_shm_files() {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev/shm", ec)) {
    const std::string name = e.path().filename().string();
    if (is_fastdds(name)) out.insert(name);
  }
  return out;
}

}  // namespace spikeservo::testing
