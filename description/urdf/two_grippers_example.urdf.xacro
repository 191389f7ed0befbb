<?xml version="1.0"?>
<!-- Two grippers on one parent (a bimanual cell's frame, here a bar): prefixes left_ and
     right_, each its own design; run each with bringup - -namespace /left_gripper and
     /right_gripper. -->
<robot name="two_spa_grippers" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="config_dir" default="$(find spa_gripper)/config"/>
  <xacro:include filename="spa_gripper.urdf.xacro"/>
  <link name="world"/>
  <xacro:spa_gripper prefix="left_" parent="world" design="design1"
                     config_dir="$(arg config_dir)">
    <origin xyz="0 0.4 0.5" rpy="3.14159265 0 0"/>
  </xacro:spa_gripper>
  <xacro:spa_gripper prefix="right_" parent="world" design="design3"
                     config_dir="$(arg config_dir)">
    <origin xyz="0 -0.4 0.5" rpy="3.14159265 0 0"/>
  </xacro:spa_gripper>
</robot>
