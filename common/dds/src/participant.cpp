#include "spikeservo/dds/participant.hpp"

#include "spikeservo/common/paths.hpp"
#include "spikeservo/dds/peers.hpp"
#include "spikeservo/dds/security.hpp"
#include "spikeservo/dds/throttle_filter.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>
#include <set>
#include <vector>
#include <stdexcept>

namespace spikeservo::dds {

using eprosima::fastrtps::types::ReturnCode_t;

void load_profiles(const std::filesystem::path& file) {
  static std::mutex mutex;
  static std::set<std::filesystem::path> loaded;
  const std::lock_guard lock(mutex);
  if (loaded.contains(file)) return;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw std::runtime_error("DDS profiles file not found: " + file.string());
  }
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(file.string()) !=
      ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot parse DDS profiles file " + file.string());
  }
  loaded.insert(file);
}

namespace {
// For client profiles, SPIKESERVO_DISCOVERY_SERVER=ip:port replaces the server address, so one
// shipped profile serves every deployment (the XML itself cannot read the environment).
void apply_discovery_server_env(fdds::DomainParticipantQos& qos) {
  auto& discovery = qos.wire_protocol().builtin.discovery_config;
  if (discovery.discoveryProtocol != eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT) return;
  const char* env = std::getenv("SPIKESERVO_DISCOVERY_SERVER");
  if (env == nullptr || *env == '\0') {
    spdlog::warn("SPIKESERVO_DISCOVERY_SERVER is not set: looking for the discovery server at the profile's "
                 "placeholder address (127.0.0.1:11811)");
    return;
  }
  const std::string text(env);
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || discovery.m_DiscoveryServers.empty()) {
    throw std::runtime_error("SPIKESERVO_DISCOVERY_SERVER='" + text + "': expected ip:port");
  }
  eprosima::fastrtps::rtps::Locator_t locator;
  eprosima::fastrtps::rtps::IPLocator::setIPv4(locator, text.substr(0, colon));
  const int port = std::atoi(text.c_str() + colon + 1);
  if (port <= 0 || port > 65535 || !eprosima::fastrtps::rtps::IPLocator::isIPv4(text.substr(0, colon))) {
    throw std::runtime_error("SPIKESERVO_DISCOVERY_SERVER='" + text + "': expected ip:port");
  }
  eprosima::fastrtps::rtps::IPLocator::setPhysicalPort(locator, static_cast<uint16_t>(port));
  auto& server = discovery.m_DiscoveryServers.front();
  server.metatrafficUnicastLocatorList.clear();
  server.metatrafficUnicastLocatorList.push_back(locator);
}

// Fast DDS gives a new participant the lowest id whose shared-memory ports no live process
// listens on, so a service restarted after a SIGKILL took over its dead predecessor's ports. Its
// peers, still holding those ports from before, then intermittently never delivered to it
// (measured in the fault suite: a restarted camera got no State, a restarted physics no Command,
// for minutes). An id whose port files do not exist at all makes the peers open the ports afresh.
// Among the first free ids one is picked by pid, so two services starting at once rarely
// collide; the CLI counts from the top (`from_top`), so it never collides with a service. The CLI
// once kept Fast DDS's choice, and so after a SIGKILL took the dead service's orphaned ports
// (their files exist, nobody holds them): up.sh's readiness check right after a restart then saw
// none of the surviving services for 40 s (a stress run of the suite, docs/reliability.md).
int fresh_shm_participant_id(int domain_id, bool from_top) {
  constexpr int kMaxId = 119;  // 7411 + 250 d + 2 id stays inside domain d's 250 ports
  std::vector<int> free_ids;
  for (int k = 0; k <= kMaxId && free_ids.size() < 8; ++k) {
    const int id = from_top ? kMaxId - k : k;
    const int meta_port = 7400 + 250 * domain_id + 10 + 2 * id;
    std::error_code ec;
    const bool used = std::filesystem::exists("/dev/shm/fastrtps_port" + std::to_string(meta_port), ec) ||
                      std::filesystem::exists("/dev/shm/fastrtps_port" + std::to_string(meta_port + 1), ec);
    if (!used) free_ids.push_back(id);
  }
  if (free_ids.empty()) return -1;  // Fast DDS's own choice
  return free_ids[static_cast<std::size_t>(getpid()) % free_ids.size()];
}

bool uses_shared_memory(const fdds::DomainParticipantQos& qos) {
  for (const auto& t : qos.transport().user_transports) {
    if (std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(t)) return true;
  }
  return qos.transport().use_builtin_transports;
}

bool uses_security(const fdds::DomainParticipantQos& qos) {
  for (const auto& p : qos.properties().properties()) {
    if (p.name() == "dds.sec.auth.plugin") return true;
  }
  return false;
}

// A secure profile names the plugins; the files are this participant's own, so they are added
// here (one shipped XML cannot hold a per-node certificate path).
std::string apply_security_files(fdds::DomainParticipantQos& qos, const ParticipantOptions& options) {
  if (!uses_security(qos)) return {};
  const auto dir = resolve_security_dir(options.security_dir);
  std::string identity = resolve_security_identity(options.identity);
  for (auto& [name, value] : security_file_properties(dir, identity)) {
    qos.properties().properties().emplace_back(std::move(name), std::move(value));
  }
  return identity;
}
}  // namespace

Participant::Participant(const ParticipantOptions& options)
    : domain_id_(options.domain_id), profile_(options.profile) {
  const auto file = options.profiles_file.empty() ? dds_profiles_file() : options.profiles_file;
  load_profiles(file);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  // Read the profile into a QoS object we own, so the participant name can be set; the profile's
  // transports and discovery settings come with it (copying PARTICIPANT_QOS_DEFAULT would not).
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options.profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("no participant profile '" + options.profile + "' in " + file.string());
  }
  if (!options.name.empty()) qos.name(options.name);
  apply_discovery_server_env(qos);
  apply_peers_from_env(qos);
  security_identity_ = apply_security_files(qos, options);
  if (options.fresh_shm_ports && qos.wire_protocol().participant_id < 0 && uses_shared_memory(qos)) {
    qos.wire_protocol().participant_id = fresh_shm_participant_id(options.domain_id, options.fresh_from_top);
  }
  participant_ = factory->create_participant(options.domain_id, qos);
  if (participant_ == nullptr) {
    throw std::runtime_error("cannot create DDS participant on domain " + std::to_string(options.domain_id) +
                             " with profile '" + options.profile + "'" +
                             (security_identity_.empty() ? std::string()
                                                         : " (DDS-Security refused identity '" + security_identity_ +
                                                               "': see the Fast DDS error above)"));
  }
  id_ = participant_id_of(participant_->guid().guidPrefix);
  // Before any endpoint: this participant's writers then filter for throttled readers themselves.
  register_throttle_filter(*participant_);
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    factory->delete_participant(participant_);
    throw std::runtime_error("cannot create DDS publisher/subscriber");
  }
  spdlog::debug("DDS participant '{}' on domain {} (profile {}{})", options.name, options.domain_id, options.profile,
                security_identity_.empty() ? std::string() : ", secure identity " + security_identity_);
}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  if (participant_->delete_contained_entities() != ReturnCode_t::RETCODE_OK) {
    spdlog::warn("DDS: could not delete all entities of the participant");
  }
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

std::string participant_id_of(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) {
  std::string out;
  out.reserve(2 * prefix.size);
  for (const auto octet : prefix.value) out += fmt::format("{:02x}", octet);
  return out;
}

fdds::Topic& Participant::topic(const std::string& name, fdds::TypeSupport type) {
  if (auto it = topics_.find(name); it != topics_.end()) return *it->second;
  const std::string type_name = type.get_type_name();
  if (participant_->find_type(type_name).empty() && type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot register DDS type " + type_name);
  }
  fdds::Topic* t = participant_->create_topic(name, type_name, fdds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw std::runtime_error("cannot create DDS topic " + name);
  topics_.emplace(name, t);
  return *t;
}

}  // namespace spikeservo::dds
