<?xml version="1.0" encoding="UTF-8"?>
<!--
  Loopback-only Cyclone DDS profile: the default for `./lvt demo`, tests and benchmarks.
  Nothing leaves the host: only the lo interface, no multicast, unicast discovery to
  127.0.0.1. Select it with CYCLONEDDS_URI=file://<repo>/deploy/cyclonedds/loopback.xml
  (ctest sets this for every test) or [lab] cyclonedds_profile in the lab config.
-->
<CycloneDDS xmlns="https://cdds.io/config"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/releases/0.10.x/etc/cyclonedds.xsd">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" priority="default" multicast="false"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <!-- 1 KB+ samples (UnitCalibration is ~70 KB) fragment anyway; keep UDP datagrams
           well below the loopback MTU default. -->
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <!-- Without multicast, a participant finds its peers by unicasting to every port of
           the participant-index range on the peers below; each index is one participant on
           this host and domain. 32 covers a full virtual lab (labsim, 3 services per unit
           for up to 8 units, tracker, calibrator, recorder, lvt tools) while keeping the
           discovery fan-out small. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
    <Internal>
      <!-- Room for bursts while a process waits for a core (2-core machines, 8 units at
           1 kHz): a datagram dropped by a full socket buffer must be retransmitted from the
           writer's history (KEEP_LAST 32 per key, docs/dds.md), and after 32 newer samples
           it is gone. "default" minimum: where the kernel allows less (net.core.rmem_max),
           Cyclone takes what it can get instead of refusing to start. -->
      <SocketReceiveBufferSize min="default" max="4MiB"/>
    </Internal>
  </Domain>
</CycloneDDS>
