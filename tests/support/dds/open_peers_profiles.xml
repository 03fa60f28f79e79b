<?xml version="1.0" encoding="UTF-8"?>
<!--
  Test-only participant profile: an intruder that knows the hosts (SPIKESERVO_PEERS) and the
  ports, as spikeservo_secure_peers uses them, but has no certificate and no security plugins
  (tests/secure_multihost_test.cpp). Its endpoints use the shipped file's QoS profiles.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>test_open_udp_peers</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>16</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <!-- spikeservo_secure_peers without DDS-Security. -->
    <participant profile_name="test_open_peers">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>test_open_udp_peers</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
        <propertiesPolicy>
          <properties>
            <property><name>spikeservo.peers_from</name><value>SPIKESERVO_PEERS</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
  </profiles>
</dds>
