<?xml version="1.0"?>
<!-- The SRDF of spa_gripper_standalone.urdf.xacro. -->
<robot name="spa_gripper" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="prefix" default=""/>
  <xacro:include filename="spa_gripper.srdf.xacro"/>
  <xacro:spa_gripper_srdf prefix="$(arg prefix)"/>
</robot>
