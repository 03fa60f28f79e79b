#include "spikeservo/testing/keystore.hpp"

#include "spikeservo/testing/service_set.hpp"

namespace spikeservo::testing {

Keystore::Keystore(const std::string& make_certs_args) {
  const auto script = ServiceSet::source_dir() / "deploy" / "security" / "make-certs.sh";
  // The grants come from the built CLI's topic table: the build under test, not a default one.
  result_ = run_command("SPIKESERVO_BUILD_DIR=" + shell_quote(ServiceSet::build_dir().string()) + " bash " +
                            shell_quote(script.string()) + " --out " + shell_quote(dir().string()) + " " +
                            make_certs_args,
                        std::chrono::seconds(60));
}

}  // namespace spikeservo::testing
