# Generated from los_interfaces_py/scenarios for scenario 6.3a by
#   python -m los_interfaces_py.params <workspace root>
# Use with: ros2 run <pkg> <node> --ros-args --params-file <this file> [-p use_sim_time:=true]
# time_origin -1: scenario time t = 0 is each node's first sample (wall or sim time).
command_link:
  ros__parameters: {input_topic: observer/cmd, output_topic: robot/cmd, message_type: geometry_msgs/msg/TwistStamped,
    delay: 0.0, jitter: 0.0, drop_probability: 0.0, seed: 0}
robot_sim:
  ros__parameters:
    sample_time: 0.1
    time_origin: -1.0
    start: [0.0, 0.0]
    speed: 10.31
    initial_heading: 0.7853981633974483
    max_turn_rate: 0.0
