# Not a paper scenario: example 6.4's target, robot and command delay (n = 2, predictor on), the
# target starting farther out (capture at about 57 s instead of 24 s), four sensors instead of
# two, and the project's default estimator (no estimation section: matrix fusion, IMM target,
# commanded robot, the chi-square gate and the sensors' health monitor). Used to test the health
# monitor: with one of four sensors corrupted for 20 s the other three carry the fusion.
name: redundant_sensors
description: '6.4 with four sensors and the default estimator (health monitor on)'
sample_time: 0.5
duration: 300.0
capture_radius: 2.0
observer:
  position: [-10.0, -10.0]
target:
  motion:
    type: time_varying_heading
    start: [300.0, 300.0]
    speed: 4.0
    heading0: 2.5
    amplitude: 0.8
    angular_frequency: 0.1
    heading_rate: 0.0
  process_noise_std: 0.5
robot:
  start: [0.0, 0.0]
  speed: 8.0
  process_noise_std: 1.0
sensors:
- name: sensor_1
  position: [-10.0, -10.0]
  sigma_range: 0.5
  sigma_bearing: 0.002
  seed: 1
- name: sensor_2
  position: [40.0, -30.0]
  sigma_range: 0.3
  sigma_bearing: 0.004
  seed: 2
- name: sensor_3
  position: [-40.0, 30.0]
  sigma_range: 0.4
  sigma_bearing: 0.003
  seed: 3
- name: sensor_4
  position: [60.0, 10.0]
  sigma_range: 0.4
  sigma_bearing: 0.003
  seed: 4
guidance: {source: fused, correction_gain: 0.5}
delay: {steps: 2, predictor: true}
