<?xml version="1.0" encoding="UTF-8" ?>
<!--
  gmss_ros Fast DDS profile for discovery ranges other than LOCALHOST (SUBNET, the ROS 2
  default; SYSTEM_DEFAULT), loaded by the nodes only with GMSS_FASTDDS_PROFILE=network (or
  point FASTRTPS_DEFAULT_PROFILES_FILE here).  Same transports as Fast DDS's built-in set
  (shared memory + UDPv4 with default settings), except an 8 MB shared-memory segment instead
  of 512 kB: see fastdds_localhost.xml for why.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>gmss_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>gmss_udpv4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="gmss_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>gmss_shm</transport_id>
          <transport_id>gmss_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
