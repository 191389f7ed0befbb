# Gripper setup: the real rig (Arduino Mega 2560 on USB serial), for sensor_driver.
# Use: sensor_driver --ros-args --params-file config/hardware.yaml
# The calibration below is the emulator's (0.25 deg per flex count, zero at count 100; a
# ratiometric 0.5-4.5 V, 0-80 psi pressure sensor): ASSUMPTION until calibrate_flex has been
# run on your fingers (it rewrites <finger>.flex_coefficients in this file).
# The motor-speed clip and the ambient pressure are the pump's (pump.max_motor_speed and
# pump.atmospheric_pressure, from config/pump.yaml, as the controllers use them).
/**/sensor_driver:
  ros__parameters:
    port: /dev/ttyACM0
    baudrate: 115200
    fingers: [left, right]
    command_rate: 100.0
    command_timeout: 0.2
    link_timeout: 0.1
    reconnect_interval: 0.5
    left:
      flex_coefficients: [-0.436332313, 0.004363323]
      pressure_full_scale: 551580.58
      pressure_low_fraction: 0.1
      pressure_high_fraction: 0.9
    right:
      flex_coefficients: [-0.436332313, 0.004363323]
      pressure_full_scale: 551580.58
      pressure_low_fraction: 0.1
      pressure_high_fraction: 0.9
