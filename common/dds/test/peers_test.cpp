// Unicast discovery among listed hosts (spikeservo/dds/peers.hpp): what a profile with
// spikeservo.peers_from turns SPIKESERVO_PEERS into, and the errors for a wrong list. On one host
// the list is just 127.0.0.1, so the secure multi-host profile also runs here without root.
#include "spikeservo/dds/endpoints.hpp"
#include "spikeservo/dds/participant.hpp"
#include "spikeservo/dds/peers.hpp"
#include "spikeservo/dds/topics.hpp"
#include "spikeservo/common/paths.hpp"
#include "spikeservo/testing/domain_lease.hpp"
#include "spikeservo/testing/keystore.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spikeservo/msg/CommandPubSubTypes.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>

namespace spikeservo::dds {
namespace {

using namespace std::chrono_literals;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
namespace wire = spikeservo::msg;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

fdds::DomainParticipantQos secure_peers_qos() {
  load_profiles(dds_profiles_file());
  fdds::DomainParticipantQos qos;
  EXPECT_EQ(fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile("spikeservo_secure_peers",
                                                                                             qos),
            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  return qos;
}

std::shared_ptr<eprosima::fastdds::rtps::UDPv4TransportDescriptor> udp_of(const fdds::DomainParticipantQos& qos) {
  for (const auto& t : qos.transport().user_transports) {
    if (auto d = std::dynamic_pointer_cast<eprosima::fastdds::rtps::UDPv4TransportDescriptor>(t)) return d;
  }
  return nullptr;
}

TEST(PeersTest, AListOfAddressesIsParsedInOrderWithoutDuplicates) {
  EXPECT_THAT(parse_peers("P", "10.0.0.1,10.0.0.2 10.0.0.1\t192.0.2.7,"),
              ElementsAre("10.0.0.1", "10.0.0.2", "192.0.2.7"));
}

TEST(PeersTest, AnEntryThatIsNotAHostsIPv4AddressIsNamedInTheError) {
  EXPECT_THAT(error_of([] { (void)parse_peers("SPIKESERVO_PEERS", "10.0.0.1,hostb"); }),
              HasSubstr("'hostb' is not an IPv4 address"));
  EXPECT_THAT(error_of([] { (void)parse_peers("SPIKESERVO_PEERS", "10.0.0.1,10.0.0"); }), HasSubstr("'10.0.0'"));
  // Discovery sent to a multicast or broadcast "peer" would reach every host on the link.
  EXPECT_THAT(error_of([] { (void)parse_peers("SPIKESERVO_PEERS", "239.255.0.1"); }), HasSubstr("multicast"));
  EXPECT_THAT(error_of([] { (void)parse_peers("SPIKESERVO_PEERS", "255.255.255.255"); }), HasSubstr("broadcast"));
  EXPECT_THAT(error_of([] { (void)parse_peers("SPIKESERVO_PEERS", " , "); }), HasSubstr("SPIKESERVO_PEERS lists no host"));
}

TEST(PeersTest, AHostThatIsNotInTheListIsToldSoWithBothLists) {
  EXPECT_THAT(own_peer_addresses("P", {"10.0.0.1", "10.0.0.2"}, {"127.0.0.1", "10.0.0.2"}), ElementsAre("10.0.0.2"));
  const auto e = error_of([] { (void)own_peer_addresses("SPIKESERVO_PEERS", {"10.0.0.1"}, {"127.0.0.1", "10.9.9.9"}); });
  EXPECT_THAT(e, HasSubstr("(127.0.0.1,10.9.9.9)"));
  EXPECT_THAT(e, HasSubstr("SPIKESERVO_PEERS=10.0.0.1"));
  EXPECT_THAT(local_ipv4_addresses(), ::testing::Contains("127.0.0.1"));
}

TEST(PeersTest, TheSecurePeersProfileWithoutItsVariableFailsBeforeTouchingTheNetwork) {
  unsetenv("SPIKESERVO_PEERS");
  auto qos = secure_peers_qos();
  EXPECT_THAT(error_of([&] { (void)apply_peers_from_env(qos); }), HasSubstr("SPIKESERVO_PEERS, which is not set"));
  ParticipantOptions o;
  o.profile = "spikeservo_secure_peers";
  EXPECT_THROW({ Participant p(o); }, std::invalid_argument);
}

TEST(PeersTest, ThePeersBecomeInitialPeersAndTheOwnAddressTheOnlyInterfaceWithoutMulticast) {
  setenv("SPIKESERVO_PEERS", "192.0.2.1,127.0.0.1", 1);
  auto qos = secure_peers_qos();
  ASSERT_TRUE(apply_peers_from_env(qos));
  using eprosima::fastrtps::rtps::IPLocator;
  const auto& builtin = qos.wire_protocol().builtin;
  std::vector<std::string> peers;
  for (const auto& l : builtin.initialPeersList) {
    peers.push_back(IPLocator::ip_to_string(l));
    EXPECT_EQ(l.port, 0U) << "no port: every participant id of the host up to maxInitialPeersRange";
  }
  EXPECT_THAT(peers, ElementsAre("192.0.2.1", "127.0.0.1"));
  EXPECT_TRUE(builtin.metatrafficMulticastLocatorList.empty());
  EXPECT_TRUE(qos.wire_protocol().default_multicast_locator_list.empty());
  ASSERT_EQ(builtin.metatrafficUnicastLocatorList.size(), 1U);
  EXPECT_EQ(IPLocator::ip_to_string(*builtin.metatrafficUnicastLocatorList.begin()), "127.0.0.1");
  ASSERT_EQ(qos.wire_protocol().default_unicast_locator_list.size(), 1U);
  const auto udp = udp_of(qos);
  ASSERT_NE(udp, nullptr);
  EXPECT_THAT(udp->interfaceWhiteList, ElementsAre("127.0.0.1"));
  EXPECT_EQ(udp->maxInitialPeersRange, 16U);
  for (const auto& p : qos.properties().properties()) EXPECT_NE(p.name(), std::string(kPeersProperty));
  // The profile registry's own descriptor is untouched: the next participant starts afresh.
  EXPECT_TRUE(udp_of(secure_peers_qos())->interfaceWhiteList.empty());
}

TEST(PeersTest, TwoCertifiedParticipantsOnTheLoopbackPeerListExchangeCommands) {
  setenv("SPIKESERVO_PEERS", "127.0.0.1", 1);
  const testing::Keystore keystore;
  ASSERT_TRUE(keystore.ok()) << keystore.result().err;
  const testing::DomainLease lease;
  auto options = [&](const std::string& identity) {
    ParticipantOptions o;
    o.domain_id = lease.id();
    o.profile = "spikeservo_secure_peers";
    o.name = "spikeservo/" + identity;
    o.identity = identity;
    o.security_dir = keystore.dir();
    return o;
  };
  Participant physics(options("physics")), expert(options("expert"));
  Writer<wire::CommandPubSubType> writer(expert, topics::kCommand);
  Reader<wire::CommandPubSubType> reader(physics, topics::kCommand, {}, qos::kStream);
  // 20 s: authentication and key exchange take well under a second here, several under load.
  ASSERT_TRUE(writer.wait_for_matched(1, 20s) && reader.wait_for_matched(1, 20s));
  wire::Command c;
  c.step(7);
  writer.write(c);
  ASSERT_TRUE(writer.wait_for_acknowledgments(10s));
  ASSERT_TRUE(reader.take(c));
  EXPECT_EQ(c.step(), 7U);
}

}  // namespace
}  // namespace spikeservo::dds
