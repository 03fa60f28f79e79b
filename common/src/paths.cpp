#include "spikeservo/common/paths.hpp"

#include <cstdlib>

#ifndef SPIKESERVO_SOURCE_DIR
#error "SPIKESERVO_SOURCE_DIR must be defined by the build"
#endif

namespace spikeservo {
namespace {
std::filesystem::path env_or(const char* name, const std::filesystem::path& fallback) {
  const char* value = std::getenv(name);
  return (value != nullptr && *value != '\0') ? std::filesystem::path(value) : fallback;
}
}  // namespace

std::filesystem::path source_dir() { return std::filesystem::path(SPIKESERVO_SOURCE_DIR); }

std::filesystem::path config_dir() { return env_or("SPIKESERVO_CONFIG_DIR", source_dir() / "deploy" / "config"); }

std::filesystem::path dds_profiles_file() {
  return env_or("SPIKESERVO_DDS_PROFILES", source_dir() / "deploy" / "dds" / "spikeservo_profiles.xml");
}

}  // namespace spikeservo
