#include "spikeservo/dds/node_runtime.hpp"

#include "spikeservo/common/logging.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/common/process_tuning.hpp"
#include "spikeservo/common/worker_namespace.hpp"
#include "spikeservo/dds/security.hpp"

#include <signal.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <cstdlib>
#include <stdexcept>

namespace spikeservo::dds {

NodeRuntime make_node_runtime(const ServiceOptions& options) {
  init_logging(options.node, options.log_level);
  keep_heap_resident();
  NodeRuntime rt;
  rt.ns = resolve_namespace(options.ns);
  rt.node = qualified_node_name(rt.ns, options.node);
  rt.shutdown = std::make_unique<ShutdownSignal>();
  rt.participant.domain_id = resolve_domain_id(options.domain_id);
  rt.participant.profile = resolve_dds_profile(options.dds_profile);
  rt.participant.profiles_file = dds_profiles_file();
  rt.participant.name = "spikeservo/" + rt.node;
  rt.participant.identity = node_security_identity(options.node);
  // A service restarted after a SIGKILL must not take over its predecessor's ports (its peers
  // could stay deaf to it), and neither may the CLI: with Fast DDS's choice, up.sh's readiness
  // check right after a restart took the dead service's ports and saw no survivor for 40 s. The
  // CLI takes its fresh id from the top of the range, away from the services'. (With fresh ports
  // a `spikeservo status` right after a SIGKILL once found no physics within 45 s while physics
  // still sent to the dead ports; up.sh's readiness check therefore retries with a new CLI.)
  rt.participant.fresh_shm_ports = true;
  rt.participant.fresh_from_top = options.node == "cli";
  spdlog::info("starting on DDS domain {} (profile {}{})", rt.participant.domain_id, rt.participant.profile,
               rt.ns.empty() ? std::string() : ", namespace " + rt.ns);
  if (const char* env = std::getenv("SPIKESERVO_EXIT_WITH_PID"); env != nullptr && *env != '\0') {
    const pid_t watched = static_cast<pid_t>(std::atol(env));
    if (watched <= 0) throw std::invalid_argument(std::string("SPIKESERVO_EXIT_WITH_PID='") + env + "' is not a pid");
    ShutdownSignal* shutdown = rt.shutdown.get();
    rt.parent_watch = std::jthread([watched, shutdown](const std::stop_token& stop) {
      std::mutex mutex;
      std::condition_variable_any cv;
      std::unique_lock lock(mutex);
      // Wakes every 200 ms, or at once when the runtime is destroyed (stop requested).
      while (!cv.wait_for(lock, stop, std::chrono::milliseconds(200), [] { return false; }) && !stop.stop_requested()) {
        if (kill(watched, 0) != 0 && errno == ESRCH) {
          spdlog::warn("process {} (SPIKESERVO_EXIT_WITH_PID) is gone: shutting down", watched);
          shutdown->request();
          return;
        }
      }
    });
  }
  return rt;
}

}  // namespace spikeservo::dds
