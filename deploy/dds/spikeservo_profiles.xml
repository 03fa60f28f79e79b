<?xml version="1.0" encoding="UTF-8"?>
<!--
  spikeservo DDS profiles for Fast DDS 2.9. Every participant and endpoint is created from a
  profile here by name (common/dds). Topic -> role mapping: common/dds/include/spikeservo/dds/topics.hpp.
  Data-sharing is OFF everywhere: it would put fast_datasharing_* files in /dev/shm that
  `fastdds shm clean` cannot remove after a crash.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- Same-host shared memory. 4 MiB segments leave room for camera frames. -->
      <transport_descriptor>
        <transport_id>shm_local</transport_id>
        <type>SHM</type>
        <segment_size>4194304</segment_size>
      </transport_descriptor>
      <!-- UDP restricted to the loopback interface: nothing leaves the host. -->
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
      <!-- UDP on every interface, for the opt-in multi-host profile only. -->
      <transport_descriptor>
        <transport_id>udp_network</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>

    <!-- DEFAULT. Shared memory only: discovery and data never touch a network interface, so tests
         and CI cannot reach other hosts. Fast lease announcements (200 ms) bound late-join
         discovery; a 5 s lease lets peers forget a killed process quickly. -->
    <participant profile_name="spikeservo_local">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>shm_local</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>200000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- UDP on 127.0.0.1 only, unicast discovery via initial peers; no multicast. Use it to
         measure the network path or where /dev/shm is unavailable. -->
    <participant profile_name="spikeservo_loopback_udp">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>udp_loopback</transport_id>
        </userTransports>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>200000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- OPT-IN, multi-host: a client of a Fast DDS discovery server (`fastdds discovery -i 0`).
         The server address below is a placeholder; SPIKESERVO_DISCOVERY_SERVER=ip:port replaces it. -->
    <participant profile_name="spikeservo_discovery_client">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>udp_network</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>127.0.0.1</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <clientAnnouncementPeriod><sec>0</sec><nanosec>250000000</nanosec></clientAnnouncementPeriod>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- SECURE, same host: spikeservo_local plus DDS-Security (PKI-DH authentication,
         Access-Permissions, AES-GCM-GMAC). The plugins are named here; each participant's
         certificate, key, governance and permissions files come from SPIKESERVO_SECURITY_DIR
         (deploy/security/make-certs.sh) and its identity, see docs/security.md. -->
    <participant profile_name="spikeservo_secure">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>shm_local</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>200000000</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>20000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>

    <!-- SECURE, multi-host: simple discovery by unicast to the listed hosts, no discovery server
         (Fast DDS 2.9 has no secure one: docs/security.md), with spikeservo_secure's plugins.
         SPIKESERVO_PEERS lists every host's IPv4 address (deploy/multihost/*-secure.env);
         spikeservo/dds/peers.cpp makes them the initial peers, and this host's own listed address
         the only interface, unicast locator and whitelist entry: nothing is multicast. 16 peer
         ports per host: up to 16 participants on one host find each other (docs/deployment.md
         gives the ports to open). Announcements every 0.5 s bound a late joiner's wait. -->
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_peers</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>16</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="spikeservo_secure_peers">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>udp_peers</transport_id>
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
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>

    <!-- Every reliable writer heartbeats every 50 ms (default 3 s): readers acknowledge on
         heartbeats, so wait_for_acknowledgments() and loss repair take at most ~50 ms. -->

    <!-- stream: one sample per control step (state, command, features, snn_telemetry). Every step
         must arrive, in order; lockstep paces the writer, and 1024 samples of history let a slow
         recorder catch up without ever blocking physics. The writer is TRANSIENT_LOCAL so that a
         recorder whose reader it matches late (discovery completes on each side at its own
         moment) still gets the episode's first steps; the lockstep readers are VOLATILE and are
         never replayed anything. No heartbeat with every sample once the history is full (Fast
         DDS's default): it cost every matched reader, a viewer's too, messages and wake-ups each
         step, and one sample per step gains nothing from it; loss is repaired on the 50 ms
         heartbeat (docs/architecture.md). -->
    <data_writer profile_name="stream_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="stream_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- lockstep: the readers a lockstep step waits on (physics's Command and Features, the
         expert's and the camera's State, snn_inference's Features). As stream_reader, but KEEP_ALL
         up to 1024 unread samples: a later sample never evicts an unread one. With KEEP_LAST, a
         flood of other writers' samples on the same topic evicted the active source's Command
         before physics took it, and the step ran on the watchdog (docs/reliability.md). When the
         reader is full it refuses new samples and reliable writers send them again after their
         next heartbeat (50 ms), so a sample is delayed, never lost. -->
    <data_reader profile_name="lockstep_reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>1024</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- recorder: the learner's and the evaluator's readers of the stream topics. Like
         stream_reader but TRANSIENT_LOCAL: what a stream writer wrote before it matched this
         reader arrives from its history (old episodes' samples are ignored by episode id). -->
    <data_reader profile_name="recorder_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1024</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- request: episode_request. Must reach physics, but must never be replayed to a physics that
         restarts later (it would rerun an old episode), hence VOLATILE. -->
    <data_writer profile_name="request_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="request_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- events: episode_status. A client that joins just after an episode ended still learns how
         it ended, so the last few events are kept for late joiners. -->
    <data_writer profile_name="events_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="events_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- latched: source_select, node_status, camera_image. Only the current value matters, and a
         node that (re)joins must get it at once (per key for node_status). Room for 256 keys
         (Fast DDS's default is 10): beyond 10 node names every write blocked and then failed, so
         a few stray or hostile names could have hidden the real nodes' status. -->
    <data_writer profile_name="latched_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>256</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="latched_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>256</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>8</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- selections: physics's source_select reader. Latched, but the newest 16: two selections
         written within one step wait must both reach physics, which reads them between steps. -->
    <data_reader profile_name="selections_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- weights: snn_weights. Latched, but the newest 9 versions (one per key-less topic): a
         plan flies a version up to N <= 8 old, and an snn_inference that joins late gets them all
         in order. 9 sets of 38 kB each stay in the writer's history. -->
    <data_writer profile_name="weights_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>9</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="weights_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>9</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>

    <!-- viewer: camera_image. Viewers want the newest frame; nothing on the lockstep path may wait
         for them. -->
    <data_writer profile_name="viewer_writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_writer>
    <data_reader profile_name="viewer_reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
    </data_reader>
  </profiles>
</dds>
