#include "spikeservo/testing/keystore.hpp"

#include "spikeservo/testing/service_set.hpp"

#include <cstdlib>

namespace spikeservo::testing {

Keystore::Keystore(const std::string& make_certs_args) {
  char tmpl[] = "/tmp/spikeservo-keystore-XXXXXX";
  dir_ = mkdtemp(tmpl);
  const auto script = ServiceSet::source_dir() / "deploy" / "security" / "make-certs.sh";
  result_ = run_command("bash " + shell_quote(script.string()) + " --out " + shell_quote(dir_.string()) + " " +
                            make_certs_args,
                        std::chrono::seconds(60));
}

Keystore::~Keystore() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

}  // namespace spikeservo::testing
