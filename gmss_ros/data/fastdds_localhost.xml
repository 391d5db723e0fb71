<?xml version="1.0" encoding="UTF-8" ?>
<!--
  gmss_ros Fast DDS profile for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (what the nodes load
  when FASTRTPS_DEFAULT_PROFILES_FILE is not set; see gmss_ros.nodes._common.fastdds_profile).

  Only change against the defaults: an 8 MB shared-memory segment instead of 512 kB.  A rate-0
  replay writes 50 kB blocks faster than a busy reader drains them; a 512 kB segment then
  overflows, the sample is dropped from shared memory and repaired by the reliable protocol
  (busy-spinning resend thread; ~1 run in 20 waited for the 3 s periodic heartbeat).
  rmw_fastrtps adds its own SHM and loopback-only UDPv4 transports in LOCALHOST mode, so this
  profile lists the SHM transport only.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>gmss_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="gmss_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>gmss_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
