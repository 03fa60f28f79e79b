#include "spikeservo/testing/keystore.hpp"

#include "spikeservo/testing/service_set.hpp"

namespace spikeservo::testing {

Keystore::Keystore(const std::string& make_certs_args) {
  const auto script = ServiceSet::source_dir() / "deploy" / "security" / "make-certs.sh";
  result_ = run_command("bash " + shell_quote(script.string()) + " --out " + shell_quote(dir().string()) + " " +
                            make_certs_args,
                        std::chrono::seconds(60));
}

}  // namespace spikeservo::testing
