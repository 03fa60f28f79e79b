#include "spikeservo/dds/peers.hpp"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>

namespace spikeservo::dds {

namespace {
std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ",") + s;
  return out.empty() ? "none" : out;
}

eprosima::fastrtps::rtps::Locator_t udpv4_locator(const std::string& address) {
  eprosima::fastrtps::rtps::Locator_t l;
  l.kind = LOCATOR_KIND_UDPv4;
  eprosima::fastrtps::rtps::IPLocator::setIPv4(l, address);
  l.port = 0;  // 0: Fast DDS fills in the well-known port of the domain (and participant)
  return l;
}
}  // namespace

std::vector<std::string> parse_peers(const std::string& variable, const std::string& text) {
  std::vector<std::string> peers;
  std::size_t i = 0;
  while (i < text.size()) {
    const std::size_t end = text.find_first_of(", \t\n", i);
    const std::string item = text.substr(i, end == std::string::npos ? std::string::npos : end - i);
    i = end == std::string::npos ? text.size() : end + 1;
    if (item.empty()) continue;
    in_addr a{};
    if (inet_pton(AF_INET, item.c_str(), &a) != 1) {
      throw std::invalid_argument(variable + "='" + text + "': '" + item +
                                  "' is not an IPv4 address (expected the hosts' addresses, e.g. 10.0.0.1,10.0.0.2)");
    }
    const std::uint32_t h = ntohl(a.s_addr);
    // A multicast, broadcast or wildcard "peer" would send discovery to every host on the link.
    if (h == 0 || h == 0xFFFFFFFFU || (h >> 28) == 0xE) {
      throw std::invalid_argument(variable + "='" + text + "': '" + item +
                                  "' is not a host's unicast address (multicast, broadcast and 0.0.0.0 are refused)");
    }
    if (std::find(peers.begin(), peers.end(), item) == peers.end()) peers.push_back(item);
  }
  if (peers.empty()) {
    throw std::invalid_argument(variable + " lists no host: give every host's IPv4 address, e.g. " + variable +
                                "=10.0.0.1,10.0.0.2");
  }
  return peers;
}

std::vector<std::string> local_ipv4_addresses() {
  std::vector<std::string> out;
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return out;
  for (const ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET || (i->ifa_flags & IFF_UP) == 0) continue;
    char text[INET_ADDRSTRLEN] = {};
    sockaddr_in sin{};
    std::memcpy(&sin, i->ifa_addr, sizeof sin);
    if (inet_ntop(AF_INET, &sin.sin_addr, text, sizeof text) != nullptr) out.emplace_back(text);
  }
  freeifaddrs(list);
  return out;
}

std::vector<std::string> own_peer_addresses(const std::string& variable, const std::vector<std::string>& peers,
                                            const std::vector<std::string>& local) {
  std::vector<std::string> own;
  for (const auto& p : peers) {
    if (std::find(local.begin(), local.end(), p) != local.end()) own.push_back(p);
  }
  if (own.empty()) {
    throw std::invalid_argument("none of this host's IPv4 addresses (" + joined(local) + ") is in " + variable + "=" +
                                joined(peers) +
                                ": list every host that runs a spikeservo participant, this one included");
  }
  return own;
}

bool apply_peers_from_env(eprosima::fastdds::dds::DomainParticipantQos& qos) {
  auto& properties = qos.properties().properties();
  const auto marker = std::find_if(properties.begin(), properties.end(),
                                   [](const auto& p) { return p.name() == kPeersProperty; });
  if (marker == properties.end()) return false;
  const std::string variable = marker->value();
  properties.erase(marker);

  const char* env = std::getenv(variable.c_str());
  if (env == nullptr || *env == '\0') {
    throw std::invalid_argument("this DDS profile finds its hosts in " + variable +
                                ", which is not set: list every host's IPv4 address, e.g. " + variable +
                                "=10.0.0.1,10.0.0.2 (a hosts file in deploy/multihost/ sets it)");
  }
  const auto peers = parse_peers(variable, env);
  const auto own = own_peer_addresses(variable, peers, local_ipv4_addresses());

  auto& builtin = qos.wire_protocol().builtin;
  builtin.initialPeersList.clear();
  for (const auto& p : peers) builtin.initialPeersList.push_back(udpv4_locator(p));
  // A metatraffic unicast locator of our own also switches off the default multicast one.
  builtin.metatrafficMulticastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.clear();
  qos.wire_protocol().default_multicast_locator_list.clear();
  qos.wire_protocol().default_unicast_locator_list.clear();
  for (const auto& a : own) {
    builtin.metatrafficUnicastLocatorList.push_back(udpv4_locator(a));
    qos.wire_protocol().default_unicast_locator_list.push_back(udpv4_locator(a));
  }
  // The descriptors belong to the process-wide XML registry: change a copy, never the original.
  bool udp = false;
  for (auto& t : qos.transport().user_transports) {
    if (auto d = std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(t)) {
      auto copy = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(*d);
      copy->interfaceWhiteList = own;
      t = copy;
      udp = true;
    }
  }
  if (!udp || qos.transport().use_builtin_transports) {
    throw std::invalid_argument("a DDS profile with " + std::string(kPeersProperty) +
                                " needs exactly its own UDPv4 transport (useBuiltinTransports false)");
  }
  return true;
}

}  // namespace spikeservo::dds
