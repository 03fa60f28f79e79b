#pragma once
// A DDS-Security keystore made by deploy/security/make-certs.sh in a fresh temporary directory,
// removed on destruction. Tests and benchmarks make their own: nothing secret is committed.

#include "spikeservo/testing/subprocess.hpp"
#include "spikeservo/testing/temp_dir.hpp"

#include <filesystem>
#include <string>

namespace spikeservo::testing {

class Keystore {
 public:
  // `make_certs_args` go to make-certs.sh, e.g. "--identity intruder".
  explicit Keystore(const std::string& make_certs_args = "");
  Keystore(const Keystore&) = delete;
  Keystore& operator=(const Keystore&) = delete;

  [[nodiscard]] bool ok() const { return result_.exit_code == 0; }
  [[nodiscard]] const CommandResult& result() const { return result_; }
  [[nodiscard]] const std::filesystem::path& dir() const { return dir_.path(); }

 private:
  TempDir dir_{"spikeservo-keystore"};
  CommandResult result_;
};

}  // namespace spikeservo::testing
