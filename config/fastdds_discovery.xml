<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant discovery for the gripper's processes (bringup points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless it is set already).  Fast DDS announces a new
  participant 5 times at 100 ms, then every 3 s: a process started a moment after another
  missed the burst and waited up to 3 s for the next announcement (measured: 2.7 s from a
  controller's gains to its first sample).  Here the burst lasts 2 s and the period is 1 s.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="spa_gripper_participant" is_default_profile="true">
    <rtps>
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
