# Not a paper scenario: a waypoints target with a speed per leg, a stop and an acceleration
# limit (legs of 40, 30 and 40 m at 4, 2 and 5 m/s; 5 s standing at the second waypoint; speed
# changes at 1 m/s^2), noise-free sensors and the project's default estimator. Used to test the
# waypoint legs end to end.
name: waypoint_legs
description: 'waypoints with a speed per leg, a stop and max_accel, two noise-free sensors'
sample_time: 0.1
duration: 150.0
capture_radius: 1.0
observer:
  position: [-10.0, -10.0]
target:
  motion:
    type: waypoints
    points: [[150.0, 150.0], [110.0, 150.0], [110.0, 180.0], [70.0, 180.0]]
    speeds: [4.0, 2.0, 5.0]
    stops: [5.0, 0.0, 0.0]
    max_accel: 1.0
  process_noise_std: 0.5
robot:
  start: [0.0, 0.0]
  speed: 8.0
  process_noise_std: 1.0
sensors:
- name: sensor_1
  position: [-10.0, -10.0]
  sigma_range: 0.0
  sigma_bearing: 0.0
  seed: 1
- name: sensor_2
  position: [40.0, -30.0]
  sigma_range: 0.0
  sigma_bearing: 0.0
  seed: 2
guidance: {source: fused, correction_gain: 0.5}
delay: {steps: 0, predictor: true}
