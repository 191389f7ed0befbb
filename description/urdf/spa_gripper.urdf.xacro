<?xml version="1.0"?>
<!--
  The spa_gripper description macro: a base on the arm's flange and two soft fingers.

  <xacro:include filename="$(find spa_gripper)/description/urdf/spa_gripper.urdf.xacro"/>
  <xacro:spa_gripper prefix="" parent="tool0" design="design1">
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </xacro:spa_gripper>

  Frames: <prefix>base_link on the flange, z out of it (the approach direction); the
  fingers hang along +z from <prefix>left_finger_mount (x < 0) and <prefix>right_finger_mount
  (x > 0) and bend toward each other in the x-z plane.  Each finger is a constant-curvature
  arc drawn as SEGMENTS rigid segments: the actuated joint <prefix><side>_finger_joint carries
  the bending angle theta (rad, as joint_states publishes it) and mimic joints turn theta/(2N)
  at the base, theta/N between segments and theta/(2N) at the tip, so the segment ends lie on
  the arc's circle (robot_state_publisher fills the mimic joints).  <prefix>tcp is the grasp
  centre between the fingertips at rest.

  Dimensions and masses come from config/<design>.yaml (length, weight, max_angle), the one
  source the nodes read too; the finger spacing is the simulator's FINGER_SPACING (a test
  keeps them equal).  Width, thickness and the base's size are ASSUMPTIONS (not in the paper).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="spa_finger_spacing" value="0.090"/>
  <xacro:property name="spa_segments" value="10"/>
  <xacro:property name="spa_finger_width" value="0.020"/>
  <xacro:property name="spa_finger_thickness" value="0.015"/>
  <xacro:property name="spa_base_size" value="0.130 0.040 0.030"/>
  <xacro:property name="spa_base_height" value="0.030"/>
  <xacro:property name="spa_base_mass" value="0.35"/>

  <xacro:macro name="spa_box_inertial" params="mass x y z">
    <inertial>
      <mass value="${mass}"/>
      <inertia ixx="${mass * (y * y + z * z) / 12.0}" ixy="0" ixz="0"
               iyy="${mass * (x * x + z * z) / 12.0}" iyz="0"
               izz="${mass * (x * x + y * y) / 12.0}"/>
    </inertial>
  </xacro:macro>

  <!-- Segments k .. N of one finger: a box each, then the next joint (recursive). -->
  <xacro:macro name="spa_finger_segments" params="prefix side sign k n length mass">
    <link name="${prefix}${side}_finger_segment_${k}">
      <visual>
        <origin xyz="0 0 ${length / n / 2.0}"/>
        <geometry><box size="${spa_finger_width} ${spa_finger_thickness} ${length / n}"/></geometry>
        <material name="spa_silicone"><color rgba="0.85 0.85 0.8 1"/></material>
      </visual>
      <collision>
        <origin xyz="0 0 ${length / n / 2.0}"/>
        <geometry><box size="${spa_finger_width} ${spa_finger_thickness} ${length / n}"/></geometry>
      </collision>
      <inertial>
        <origin xyz="0 0 ${length / n / 2.0}"/>
        <mass value="${mass / n}"/>
        <inertia ixx="${mass / n * ((length / n) ** 2 + spa_finger_thickness ** 2) / 12.0}"
                 ixy="0" ixz="0"
                 iyy="${mass / n * ((length / n) ** 2 + spa_finger_width ** 2) / 12.0}" iyz="0"
                 izz="${mass / n * (spa_finger_width ** 2 + spa_finger_thickness ** 2) / 12.0}"/>
      </inertial>
    </link>
    <xacro:if value="${k &lt; n}">
      <joint name="${prefix}${side}_finger_segment_${k + 1}_joint" type="revolute">
        <parent link="${prefix}${side}_finger_segment_${k}"/>
        <child link="${prefix}${side}_finger_segment_${k + 1}"/>
        <origin xyz="0 0 ${length / n}"/>
        <axis xyz="0 ${sign} 0"/>
        <limit lower="-3.1416" upper="3.1416" effort="10" velocity="10"/>
        <mimic joint="${prefix}${side}_finger_joint" multiplier="${1.0 / n}" offset="0"/>
      </joint>
      <xacro:spa_finger_segments prefix="${prefix}" side="${side}" sign="${sign}" k="${k + 1}"
                                 n="${n}" length="${length}" mass="${mass}"/>
    </xacro:if>
    <xacro:if value="${k == n}">
      <joint name="${prefix}${side}_finger_tip_joint" type="revolute">
        <parent link="${prefix}${side}_finger_segment_${k}"/>
        <child link="${prefix}${side}_finger_tip"/>
        <origin xyz="0 0 ${length / n}"/>
        <axis xyz="0 ${sign} 0"/>
        <limit lower="-3.1416" upper="3.1416" effort="10" velocity="10"/>
        <mimic joint="${prefix}${side}_finger_joint" multiplier="${0.5 / n}" offset="0"/>
      </joint>
      <link name="${prefix}${side}_finger_tip"/>
    </xacro:if>
  </xacro:macro>

  <xacro:macro name="spa_finger" params="prefix side sign x length mass max_angle">
    <joint name="${prefix}${side}_finger_mount_joint" type="fixed">
      <parent link="${prefix}base_link"/>
      <child link="${prefix}${side}_finger_mount"/>
      <origin xyz="${x} 0 ${spa_base_height}"/>
    </joint>
    <link name="${prefix}${side}_finger_mount"/>
    <!-- The actuated joint: theta, the finger's bending angle. -->
    <joint name="${prefix}${side}_finger_joint" type="revolute">
      <parent link="${prefix}${side}_finger_mount"/>
      <child link="${prefix}${side}_finger_bend"/>
      <axis xyz="0 ${sign} 0"/>
      <limit lower="0" upper="${max_angle}" effort="5" velocity="3"/>
    </joint>
    <link name="${prefix}${side}_finger_bend"/>
    <!-- Turns theta back to the arc's first half-step, theta / (2N), at the base. -->
    <joint name="${prefix}${side}_finger_base_joint" type="revolute">
      <parent link="${prefix}${side}_finger_bend"/>
      <child link="${prefix}${side}_finger_segment_1"/>
      <axis xyz="0 ${sign} 0"/>
      <limit lower="-3.1416" upper="3.1416" effort="10" velocity="10"/>
      <mimic joint="${prefix}${side}_finger_joint" multiplier="${0.5 / spa_segments - 1.0}"
             offset="0"/>
    </joint>
    <xacro:spa_finger_segments prefix="${prefix}" side="${side}" sign="${sign}" k="1"
                               n="${spa_segments}" length="${length}" mass="${mass}"/>
  </xacro:macro>

  <!-- The gripper: prefix, parent link, an origin block, the design preset's name. -->
  <xacro:macro name="spa_gripper"
               params="prefix:='' parent design:=design1 config_dir:='$(find spa_gripper)/config' *origin">
    <xacro:property name="spa_preset"
                    value="${xacro.load_yaml(config_dir + '/' + design + '.yaml')['/**']['ros__parameters']['design']}"/>
    <joint name="${prefix}base_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${prefix}base_link"/>
      <xacro:insert_block name="origin"/>
    </joint>
    <link name="${prefix}base_link">
      <visual>
        <origin xyz="0 0 ${spa_base_height / 2.0}"/>
        <geometry><box size="${spa_base_size}"/></geometry>
        <material name="spa_base"><color rgba="0.25 0.25 0.28 1"/></material>
      </visual>
      <collision>
        <origin xyz="0 0 ${spa_base_height / 2.0}"/>
        <geometry><box size="${spa_base_size}"/></geometry>
      </collision>
      <xacro:spa_box_inertial mass="${spa_base_mass}" x="0.130" y="0.040" z="0.030"/>
    </link>
    <xacro:spa_finger prefix="${prefix}" side="left" sign="1" x="${-spa_finger_spacing / 2.0}"
                      length="${spa_preset['length']}" mass="${spa_preset['weight'] / 9.80665}"
                      max_angle="${spa_preset['max_angle']}"/>
    <xacro:spa_finger prefix="${prefix}" side="right" sign="-1" x="${spa_finger_spacing / 2.0}"
                      length="${spa_preset['length']}" mass="${spa_preset['weight'] / 9.80665}"
                      max_angle="${spa_preset['max_angle']}"/>
    <joint name="${prefix}tcp_joint" type="fixed">
      <parent link="${prefix}base_link"/>
      <child link="${prefix}tcp"/>
      <origin xyz="0 0 ${spa_base_height + spa_preset['length']}"/>
    </joint>
    <link name="${prefix}tcp"/>
  </xacro:macro>
</robot>
