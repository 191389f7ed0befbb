cmake_minimum_required(VERSION 3.8)
project(control_msgs)

# A stand-in for ros-controls/control_msgs with exactly the three types spa_gripper serves,
# for PyPI-only ROS 2 installs that have no control_msgs (see README.md). A full ROS 2
# install uses the real package instead.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GripperCommand.msg"
  "action/GripperCommand.action"
  "action/ParallelGripperCommand.action"
  DEPENDENCIES sensor_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
