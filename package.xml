<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spa_gripper</name>
  <version>0.1.0</version>
  <description>
    Model-based control of a two-finger soft pneumatic gripper driven by syringe pumps:
    Euler-beam finger model, syringe-pump pressure model, per-finger LQR, simulated plant,
    Arduino serial driver and synchronized grasping.
  </description>
  <maintainer email="maintainers@spa-gripper.org">spa_gripper maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>control_msgs</depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <!-- pip only: nfoursid (N4SID), rosbags (bag I/O without ROS); see requirements.txt -->

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
