# Not a paper scenario: a target that replays a recorded track (recorded_track.csv next to this
# file: 61 rows, one a second, x = 150 - 3 t + 8 sin(0.15 t), y = 150 + 25 sin(0.06 t),
# rounded to mm), a cubic spline between the rows, straight on after the last row; noise-free
# sensors and the project's default estimator. Used to test the trajectory motion end to end.
name: recorded_track
description: 'a recorded track from a CSV file (cubic spline), two noise-free sensors'
sample_time: 0.1
duration: 150.0
capture_radius: 1.0
observer:
  position: [-10.0, -10.0]
target:
  motion:
    type: trajectory
    file: recorded_track.csv
    interpolation: cubic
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
