<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS 0.10 configuration that keeps safetrack on this host: only the loopback interface,
  no multicast at all, unicast discovery to 127.0.0.1. Used by the DDS tests and for bench work.
    export CYCLONEDDS_URI=file:///etc/safetrack/cyclonedds-loopback.xml
  Unicast discovery probes the ports of participant indices 0..MaxAutoParticipantIndex, so at
  most MaxAutoParticipantIndex + 1 DDS processes can join one domain on this host.
  See docs/DDS.md, "Restricting DDS to loopback".
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" multicast="false"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <DontRoute>true</DontRoute>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
