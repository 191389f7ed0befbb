<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>control_msgs</name>
  <version>5.3.0</version>
  <description>
    Wire-compatible stand-in for ros-controls/control_msgs with only GripperCommand
    (msg and action) and ParallelGripperCommand, built by spa_gripper's setup when no
    control_msgs is installed. A full ROS 2 install replaces it with the real package.
  </description>
  <maintainer email="maintainers@spa-gripper.org">spa_gripper maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>sensor_msgs</depend>
  <depend>action_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
