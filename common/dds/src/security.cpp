#include "spikeservo/dds/security.hpp"

#include <cstdlib>
#include <stdexcept>

namespace spikeservo::dds {

namespace {
std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? std::string(v) : fallback;
}
}  // namespace

std::vector<std::pair<std::string, std::string>> security_file_properties(const std::filesystem::path& dir,
                                                                          const std::string& identity) {
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  const std::vector<std::pair<std::string, std::string>> files = {
      {auth + "identity_ca", "ca.cert.pem"},
      {auth + "identity_certificate", identity + ".cert.pem"},
      {auth + "private_key", identity + ".key.pem"},
      {access + "permissions_ca", "ca.cert.pem"},
      {access + "governance", "governance.p7s"},
      {access + "permissions", "permissions.p7s"},
  };
  std::vector<std::pair<std::string, std::string>> out;
  out.reserve(files.size());
  const std::filesystem::path root = std::filesystem::absolute(dir);
  for (const auto& [property, file] : files) {
    const auto path = root / file;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) {
      throw std::invalid_argument("DDS-Security: identity '" + identity + "' needs " + path.string() +
                                  ", which does not exist (make a keystore with deploy/security/make-certs.sh)");
    }
    out.emplace_back(property, "file://" + path.string());
  }
  return out;
}

std::filesystem::path resolve_security_dir(const std::filesystem::path& given) {
  const std::string dir = given.empty() ? env_or("SPIKESERVO_SECURITY_DIR", "") : given.string();
  if (dir.empty()) {
    throw std::invalid_argument(
        "this DDS profile uses DDS-Security: set SPIKESERVO_SECURITY_DIR to a keystore made by "
        "deploy/security/make-certs.sh");
  }
  return dir;
}

std::string resolve_security_identity(const std::string& given) {
  std::string identity = given.empty() ? env_or("SPIKESERVO_SECURITY_IDENTITY", "") : given;
  if (identity.empty()) {
    throw std::invalid_argument("this DDS profile uses DDS-Security, but the participant has no identity "
                                "(set SPIKESERVO_SECURITY_IDENTITY)");
  }
  return identity;
}

std::string node_security_identity(const std::string& node) { return env_or("SPIKESERVO_SECURITY_IDENTITY", node); }

}  // namespace spikeservo::dds
