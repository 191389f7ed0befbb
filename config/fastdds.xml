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

  Under ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, Jazzy's rmw_fastrtps adds its own
  shared-memory and UDP transports to whatever this profile says.  The default unicast locator
  below (UDPv4 on 127.0.0.1) keeps every participant on this profile from listening on shared
  memory for data, so nothing is sent over it either (measured: /proc/<pid>/maps shows no
  /dev/shm/fastrtps_port* segment; 10 per process without it).  Without it, a controller
  SIGKILLed and started again could stay unheard for good: the others went on writing into the
  dead process's shared-memory port, which the new process had recreated under the same name
  (eProsima/Fast-DDS issues 5053 and 5469; 1 of 45 runs of the restart test here).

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
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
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
