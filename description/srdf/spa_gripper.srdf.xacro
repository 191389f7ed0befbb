<?xml version="1.0"?>
<!--
  The gripper's SRDF macro, for an arm's own SRDF (xacro):
    <xacro:include filename="$(find spa_gripper)/description/srdf/spa_gripper.srdf.xacro"/>
    <xacro:spa_gripper_srdf prefix="" close_angle="1.745"/>
  A group <prefix>gripper with both actuated finger joints (their mimic joints follow), the
  named states <prefix>open (0 rad) and <prefix>closed (close_angle, the coordinator's), and
  the collision pairs that never matter: neighbours along a finger, every segment of a finger
  with the others of the same finger, and the base with the first segments.
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="spa_srdf_segments" value="10"/>

  <xacro:macro name="spa_finger_pairs" params="prefix side i j n">
    <xacro:if value="${j &lt;= n}">
      <disable_collisions link1="${prefix}${side}_finger_segment_${i}"
                          link2="${prefix}${side}_finger_segment_${j}" reason="Adjacent"/>
      <xacro:spa_finger_pairs prefix="${prefix}" side="${side}" i="${i}" j="${j + 1}" n="${n}"/>
    </xacro:if>
    <xacro:if value="${j &gt; n and i + 2 &lt;= n}">
      <xacro:spa_finger_pairs prefix="${prefix}" side="${side}" i="${i + 1}" j="${i + 2}"
                              n="${n}"/>
    </xacro:if>
  </xacro:macro>

  <xacro:macro name="spa_gripper_srdf" params="prefix:='' close_angle:=1.74533">
    <group name="${prefix}gripper">
      <joint name="${prefix}left_finger_joint"/>
      <joint name="${prefix}right_finger_joint"/>
    </group>
    <group_state name="${prefix}open" group="${prefix}gripper">
      <joint name="${prefix}left_finger_joint" value="0"/>
      <joint name="${prefix}right_finger_joint" value="0"/>
    </group_state>
    <group_state name="${prefix}closed" group="${prefix}gripper">
      <joint name="${prefix}left_finger_joint" value="${close_angle}"/>
      <joint name="${prefix}right_finger_joint" value="${close_angle}"/>
    </group_state>
    <end_effector name="${prefix}spa_gripper" parent_link="${prefix}tcp"
                  group="${prefix}gripper"/>
    <xacro:spa_finger_pairs prefix="${prefix}" side="left" i="1" j="2" n="${spa_srdf_segments}"/>
    <xacro:spa_finger_pairs prefix="${prefix}" side="right" i="1" j="2"
                            n="${spa_srdf_segments}"/>
    <disable_collisions link1="${prefix}base_link" link2="${prefix}left_finger_segment_1"
                        reason="Adjacent"/>
    <disable_collisions link1="${prefix}base_link" link2="${prefix}right_finger_segment_1"
                        reason="Adjacent"/>
  </xacro:macro>
</robot>
