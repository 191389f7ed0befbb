# Wire-compatible copy of control_msgs/msg/GripperCommand (ros-controls/control_msgs, jazzy).
float64 position
float64 max_effort
