<?xml version="1.0" encoding="UTF-8"?>
<!--
  LAN profile for a real lab: services on several hosts of one dedicated lab network.
  Discovery by SPDP multicast on the lab interface; data unicast (multicast only for
  discovery, so one camera stream is not flooded to every host). Set the interface to the
  lab NIC (name="enp3s0" or address="192.168.10.0"-style) before use; autodetermine picks
  the first non-loopback interface, which is wrong on a multi-homed host.
  NEVER used by tests or the demo: they run on loopback.xml only.
-->
<CycloneDDS xmlns="https://cdds.io/config"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:schemaLocation="https://cdds.io/config https://raw.githubusercontent.com/eclipse-cyclonedds/cyclonedds/releases/0.10.x/etc/cyclonedds.xsd">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface autodetermine="true" priority="default" multicast="default"/>
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
    </General>
    <Discovery>
      <ParticipantIndex>default</ParticipantIndex>
      <!-- Add <Peers> here for hosts that multicast cannot reach. -->
    </Discovery>
    <Internal>
      <!-- Larger socket buffers for 200 Hz camera frames from several units. -->
      <SocketReceiveBufferSize min="4MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
