#pragma once
// RAII ownership of a Fast DDS participant created from a named XML profile.

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <filesystem>
#include <map>
#include <string>

namespace spikeservo::dds {

namespace fdds = eprosima::fastdds::dds;

struct ParticipantOptions {
  int domain_id = 0;
  // A <participant profile_name=...> in `profiles_file`. The default keeps all traffic on this
  // host (shared memory only); see deploy/dds/spikeservo_profiles.xml.
  std::string profile = "spikeservo_local";
  std::filesystem::path profiles_file;  // empty: spikeservo::dds_profiles_file()
  std::string name;                     // participant name shown to discovery tools
  // Secure profiles only (spikeservo_secure): whose certificate and grants to use (a node's
  // name, e.g. "physics"), and the keystore. When empty, SPIKESERVO_SECURITY_IDENTITY and
  // SPIKESERVO_SECURITY_DIR supply them; see spikeservo/dds/security.hpp.
  std::string identity;
  std::filesystem::path security_dir;
  // On shared memory, take a participant id whose ports were never used (participant.cpp says
  // why): services from the lowest such ids, the short-lived CLI from the highest
  // (spikeservo/dds/node_runtime), so a CLI started next to a starting service never picks its id.
  bool fresh_shm_ports = true;
  bool fresh_from_top = false;
};

class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  // Deletes every entity it contains, then itself: this is what releases /dev/shm segments.
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  Participant(Participant&&) = delete;
  Participant& operator=(Participant&&) = delete;

  [[nodiscard]] fdds::DomainParticipant& get() { return *participant_; }
  [[nodiscard]] fdds::Publisher& publisher() { return *publisher_; }
  [[nodiscard]] fdds::Subscriber& subscriber() { return *subscriber_; }
  [[nodiscard]] int domain_id() const { return domain_id_; }
  [[nodiscard]] const std::string& profile() const { return profile_; }
  // The DDS-Security identity in use; empty for a profile without security.
  [[nodiscard]] const std::string& security_identity() const { return security_identity_; }
  // This participant's GUID prefix as 24 lower-case hex digits: how NodeStatus names it, and how
  // a peer's endpoints report matching it (participant_id_of).
  [[nodiscard]] const std::string& id() const { return id_; }

  // The topic `name` of the given type, created once and shared by this participant's endpoints.
  fdds::Topic& topic(const std::string& name, fdds::TypeSupport type);

 private:
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, fdds::Topic*, std::less<>> topics_;
  int domain_id_ = 0;
  std::string profile_;
  std::string security_identity_;
  std::string id_;
};

// The participant part (GUID prefix) of a DDS GUID, as Participant::id() writes it.
std::string participant_id_of(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix);

// Loads the profiles XML once per process (Fast DDS keeps them in a process-wide registry).
void load_profiles(const std::filesystem::path& file);

}  // namespace spikeservo::dds
