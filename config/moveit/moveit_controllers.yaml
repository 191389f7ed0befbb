# MoveIt's simple controller manager entry for the gripper as shipped (namespace /spa_gripper):
# MoveIt sends control_msgs/action/GripperCommand goals to /<controller name>/<action_ns>,
# here /spa_gripper/gripper_cmd (the coordinator's server; position = both fingers' bending
# angle, rad).  The fingers move in sync, so the command joint stands for both.
# (The coordinator also serves control_msgs/action/ParallelGripperCommand on
# /spa_gripper/parallel_gripper_cmd; MoveIt's handle for that type comes with
# moveit_ros_control_interface, not with this simple manager.)
moveit_controller_manager: moveit_simple_controller_manager/MoveItSimpleControllerManager
moveit_simple_controller_manager:
  controller_names:
    - spa_gripper
  spa_gripper:
    type: GripperCommand
    action_ns: gripper_cmd
    default: true
    joints:
      - left_finger_joint
      - right_finger_joint
    command_joint: left_finger_joint
    parallel: false
    max_effort: 0.0
    allow_failure: false
