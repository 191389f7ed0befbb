<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS settings for the gripper's processes (bringup and env.sh point
  FASTRTPS_DEFAULT_PROFILES_FILE here unless it is set already).

  Transport: UDPv4 only, no shared memory.  The first time a process sends to a reader in
  another process over shared memory it opens that reader's port and checks the port's
  listeners are alive, in the sending thread: it sleeps a third of the port's health-check
  timeout (333 ms by default) whenever a listener has not refreshed its status since the
  last check.  sim_plant's sample loop stalled 100-330 ms that way in its first second and
  whenever a new participant (an arm program) joined, and both controllers went STALE.
  Over loopback UDP a new reader costs a sendto.

  Discovery: Fast DDS announces a new participant 5 times at 100 ms, then every 3 s: a
  process started a moment after another missed the burst and waited up to 3 s for the next
  announcement (measured: 2.7 s from a controller's gains to its first sample).  Here the
  burst lasts 2 s and the period is 1 s.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>spa_gripper_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="spa_gripper_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>spa_gripper_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          <leaseDuration><sec>10</sec><nanosec>0</nanosec></leaseDuration>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
