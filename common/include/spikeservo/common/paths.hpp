#pragma once
// Where binaries find shipped files when no flag says otherwise.

#include <filesystem>

namespace spikeservo {

// The source tree this build came from (compiled in), so a build-tree binary finds deploy/.
std::filesystem::path source_dir();
// $SPIKESERVO_CONFIG_DIR, else <source>/deploy/config.
std::filesystem::path config_dir();
// $SPIKESERVO_DDS_PROFILES, else <source>/deploy/dds/spikeservo_profiles.xml.
std::filesystem::path dds_profiles_file();

}  // namespace spikeservo
