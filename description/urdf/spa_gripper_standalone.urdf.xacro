<?xml version="1.0"?>
<!-- The gripper alone (for RViz and the tests): xacro spa_gripper_standalone.urdf.xacro
     [design:=design1] [prefix:=] [config_dir:=...]. -->
<robot name="spa_gripper" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="design" default="design1"/>
  <xacro:arg name="prefix" default=""/>
  <xacro:arg name="config_dir" default="$(find spa_gripper)/config"/>
  <xacro:include filename="spa_gripper.urdf.xacro"/>
  <link name="world"/>
  <xacro:spa_gripper prefix="$(arg prefix)" parent="world" design="$(arg design)"
                     config_dir="$(arg config_dir)">
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </xacro:spa_gripper>
</robot>
