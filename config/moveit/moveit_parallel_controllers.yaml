# MoveIt's simple controller manager entry for the gripper's ParallelGripperCommand server
# (MoveIt 2.12, Jazzy, and later): use this file *instead of* moveit_controllers.yaml, not
# beside it (both claim the same joints).  MoveIt sends
# control_msgs/action/ParallelGripperCommand goals to /<controller name>/<action_ns>, here
# /spa_gripper/parallel_gripper_cmd, naming the first joint below with the planned angle
# (rad): both fingers go there (they move in sync).  Both joints are listed so that MoveIt
# finds this controller for the gripper group's trajectories; its handle commands the first
# (and logs a warning that it assumes control of that joint only).  max_effort > 0 fills command.effort:
# the largest contact force per finger, N; 0 leaves it empty (the gripper's grasp_force).
# max_velocity stays 0: the gripper paces its own moves and does not use command.velocity.
# With a prefix (bringup --prefix left_) the joints are left_left_finger_joint and so on.
moveit_controller_manager: moveit_simple_controller_manager/MoveItSimpleControllerManager
moveit_simple_controller_manager:
  controller_names:
    - spa_gripper
  spa_gripper:
    type: ParallelGripperCommand
    action_ns: parallel_gripper_cmd
    default: true
    joints:
      - left_finger_joint
      - right_finger_joint
    max_effort: 0.0
    max_velocity: 0.0
