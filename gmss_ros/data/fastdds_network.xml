<?xml version="1.0" encoding="UTF-8" ?>
<!--
  gmss_ros Fast DDS profile for a stand of several hosts (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, with or
  without ROS_STATIC_PEERS).  Opt-in: export FASTRTPS_DEFAULT_PROFILES_FILE=<share>/gmss_ros/... path of
  this file (gmss_ros/data/fastdds_network.xml) on every host; the nodes never load it by themselves.

  Same transports as Fast DDS's built-in set (shared memory for the nodes of one host + UDPv4 between
  hosts), except an 8 MB shared-memory segment instead of 512 kB (see fastdds_localhost.xml: coupling and
  bounds on one host exchange 50-kB blocks through it).  ROS_STATIC_PEERS and the discovery range still
  apply (rmw_fastrtps adds them on top of the profile).  Tested across network namespaces:
  test/test_multihost.py, bench/bench_multihost.py.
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
