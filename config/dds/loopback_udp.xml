<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the project's processes (scripts/env.sh sets FASTRTPS_DEFAULT_PROFILES_FILE
  to it): UDP on the loopback interface only, no shared-memory transport, discovery by unicast to
  127.0.0.1 (what ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST gives, less shared memory).

  Why no shared memory: a Fast DDS writer opens a reader's shared-memory port when it first sends
  to it, in the sending thread, and the port's health check there can sleep healthy_check_timeout
  / 3 (333 ms with the default 1 s) until the reader's listener shows it is alive. Every tool that
  joins the graph (ros2 topic echo, the CLI's daemon) brings new ports, and the sending thread is
  a node's control loop. UDP sends on loopback never wait for the receiver.

  Other processes need nothing of this: a stock ROS 2 tool (shared memory and UDP, any discovery
  range that includes this host) finds these nodes by their unicast announcements and talks to
  them over UDP.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>ebooster_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- 4 MiB (the kernel caps it at net.core.rmem_max; Fast DDS then warns and goes on):
             a reader at normal priority (the recorder, a test's observer) takes the 1 kHz
             streams in bursts, and a datagram the socket has no room for is lost -->
        <receiveBufferSize>4194304</receiveBufferSize>
        <!-- participants found per host: as rmw_fastrtps's LOCALHOST range -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="ebooster_graph_node" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>ebooster_loopback_udp</transport_id>
        </userTransports>
        <builtin>
          <!-- a unicast metatraffic locator, so that no multicast one is made -->
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
