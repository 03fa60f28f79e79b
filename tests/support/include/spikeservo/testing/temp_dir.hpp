#pragma once
// A directory under /tmp for one test, removed with everything in it on every way out.

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace spikeservo::testing {

// A directory under /tmp removed with everything in it when the test ends (any path).
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "spikeservo-fault") {
    std::string tmpl = "/tmp/" + prefix + "-XXXXXX";
    if (mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("mkdtemp " + tmpl + " failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

}  // namespace spikeservo::testing
