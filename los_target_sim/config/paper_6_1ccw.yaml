# Generated from los_interfaces_py/scenarios for scenario 6.1ccw by
#   python -m los_interfaces_py.params <workspace root>
# Use with: ros2 run <pkg> <node> --ros-args --params-file <this file> [-p use_sim_time:=true]
# time_origin -1: scenario time t = 0 is each node's first sample (wall or sim time).
target_sim:
  ros__parameters:
    sample_time: 0.1
    time_origin: -1.0
    motion_type: circle
    speed: 1.0
    centre: [40.0, 50.0]
    radius: 10.0
    initial_phase: 0.0
    clockwise: false
sensor_1:
  ros__parameters:
    sample_time: 0.1
    time_origin: -1.0
    sensor_1:
      position: [-5.0, -5.0]
      sigma_range: 0.0
      sigma_bearing: 0.0
      rate: 10.0
      seed: 1
sensor_2:
  ros__parameters:
    sample_time: 0.1
    time_origin: -1.0
    sensor_2:
      position: [45.0, -25.0]
      sigma_range: 0.0
      sigma_bearing: 0.0
      rate: 10.0
      seed: 2
