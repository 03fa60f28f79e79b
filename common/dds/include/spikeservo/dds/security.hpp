#pragma once
// DDS-Security files of one participant. A secure participant profile (spikeservo_secure*) names
// Fast DDS's builtin plugins; which certificate, key and signed documents they load depends on
// the participant's identity and is filled in here from a keystore made by
// deploy/security/make-certs.sh (docs/security.md).

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace spikeservo::dds {

// The participant properties (name, value) that point PKI-DH and Access-Permissions at
// `identity`'s files in keystore `dir`: <dir>/ca.cert.pem, <identity>.cert.pem, <identity>.key.pem,
// governance.p7s and permissions.p7s. Throws std::invalid_argument naming the first missing file,
// so a wrong directory or identity fails before Fast DDS reports a generic creation error.
std::vector<std::pair<std::string, std::string>> security_file_properties(const std::filesystem::path& dir,
                                                                          const std::string& identity);

// The keystore directory and identity a participant uses: the SPIKESERVO_SECURITY_DIR and
// SPIKESERVO_SECURITY_IDENTITY environment variables win over the given defaults (the identity
// default is the node name). Throws std::invalid_argument when either ends up empty.
std::filesystem::path resolve_security_dir(const std::filesystem::path& fallback);
std::string resolve_security_identity(const std::string& fallback);

}  // namespace spikeservo::dds
