<?xml version="1.0" encoding="UTF-8"?>
<!--
  LAN profile for a real lab: services on several hosts of one dedicated lab network
  (docs/operations.md, "Several hosts"). Unicast only: discovery goes to the listed peers, so
  the lab works on switches that filter multicast and nothing is flooded to other hosts.

  Before use, on each host edit the two placeholders:
    LAB_INTERFACE  the lab network interface of this host (e.g. enp3s0); a multi-homed host
                   must name it, or Cyclone picks the first interface, often the wrong one
    LAB_PEER       one <Peer> line per lab host, this host included, by address or name
  Cyclone refuses to start with a message naming LAB_INTERFACE if it is left as it is.
  The test deploy/two_hosts fills them in for two network namespaces.
  NEVER used by the demo or the other tests: they run on loopback.xml only.
-->
<CycloneDDS xmlns="https://cdds.io/config"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/releases/0.10.x/etc/cyclonedds.xsd">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="LAB_INTERFACE" priority="default" multicast="false"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <!-- Unicast discovery reaches a participant at one port per participant index on each
           peer; 32 per host covers labsim, a gateway and a controller for 8 units, tracker,
           calibrator, recorder and the lvt tools (docs/dds.md). -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="LAB_PEER"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- 200 Hz camera frames from several units arrive in bursts. -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
    </Internal>
  </Domain>
</CycloneDDS>
