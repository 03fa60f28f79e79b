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

// The keystore directory and identity a participant uses: the given value when it is set (a
// program's explicit choice wins), else the SPIKESERVO_SECURITY_DIR / SPIKESERVO_SECURITY_IDENTITY
// environment variable. Throws std::invalid_argument when neither is set.
std::filesystem::path resolve_security_dir(const std::filesystem::path& given);
std::string resolve_security_identity(const std::string& given);

// A service's identity: SPIKESERVO_SECURITY_IDENTITY when set (to run a node under another
// certificate), else its node name.
std::string node_security_identity(const std::string& node);

}  // namespace spikeservo::dds
