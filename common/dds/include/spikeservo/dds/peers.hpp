#pragma once
// Unicast discovery among a listed set of hosts, for participant profiles that name where their
// peers come from (spikeservo_secure_peers): every participant announces itself to the listed
// hosts only, nothing is multicast, and it uses only this host's own listed address. One shipped
// XML profile serves every deployment: the hosts come from the environment (a hosts file,
// deploy/multihost/*.env), which the XML itself cannot read.

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace spikeservo::dds {

// A participant profile that sets this property, e.g.
//   <property><name>spikeservo.peers_from</name><value>SPIKESERVO_PEERS</value></property>
// takes its hosts from the environment variable named by the value (apply_peers_from_env).
inline constexpr std::string_view kPeersProperty = "spikeservo.peers_from";

// The IPv4 addresses in `text` ("10.0.0.1,10.0.0.2"; commas and/or blanks), in order, without
// duplicates. Throws std::invalid_argument naming `variable` and the entry that is not an IPv4
// address, or saying that the list is empty.
std::vector<std::string> parse_peers(const std::string& variable, const std::string& text);

// This host's IPv4 interface addresses (loopback included).
std::vector<std::string> local_ipv4_addresses();

// The listed peers that are addresses of this host (`local`): the only ones a participant here
// sends from and listens on. Throws std::invalid_argument when none is, naming both lists: a
// host that runs a participant must be in the list, or its peers would never answer it.
std::vector<std::string> own_peer_addresses(const std::string& variable, const std::vector<std::string>& peers,
                                            const std::vector<std::string>& local);

// For a profile with kPeersProperty: initial peers are the listed hosts (every participant id
// from 0 to the UDPv4 transport's maxInitialPeersRange - 1 on each), the metatraffic and default
// unicast locators and the UDPv4 interface whitelist are this host's own listed addresses, and
// there are no multicast locators. Removes the property. Throws std::invalid_argument when the
// variable is unset or wrong (see above) or the profile has no UDPv4 transport. Returns whether
// the profile had the property.
bool apply_peers_from_env(eprosima::fastdds::dds::DomainParticipantQos& qos);

}  // namespace spikeservo::dds
