#pragma once
// Operator CLI configuration (deploy/config/cli.yaml): how long to wait for the services.

#include "spikeservo/common/config.hpp"

namespace spikeservo::cli {

struct CliConfig {
  double connect_timeout_s = 5.0;  // for physics to be discovered
  double ack_timeout_s = 5.0;      // for physics to acknowledge a request or selection
  double start_timeout_s = 5.0;    // for physics to report EVENT_STARTED
  double status_listen_s = 1.0;    // how long `status` collects NodeStatus samples

  template <class V>
  void visit(V& v) {
    v("connect_timeout_s", connect_timeout_s);
    v("ack_timeout_s", ack_timeout_s);
    v("start_timeout_s", start_timeout_s);
    v("status_listen_s", status_listen_s);
  }
  void validate(const config::Checker& at) const {
    at.in_range("connect_timeout_s", connect_timeout_s, 0.01, 3600.0);
    at.in_range("ack_timeout_s", ack_timeout_s, 0.01, 3600.0);
    at.in_range("start_timeout_s", start_timeout_s, 0.01, 3600.0);
    at.in_range("status_listen_s", status_listen_s, 0.01, 3600.0);
  }
};

}  // namespace spikeservo::cli
