# Not a paper scenario: example 6.4's target, robot and command delay (n = 2, predictor on) with
# three sensors reporting at different rates (every sample, every second sample, every fourth)
# and the project's default estimator (no estimation section). Used to hold the lockstep graph
# to the offline simulator when the sensors' samples do not all come at once.
name: three_sensors_rates
description: '6.4 with three sensors at 2, 1 and 0.5 Hz and the default estimator'
sample_time: 0.5
duration: 300.0
capture_radius: 2.0
observer:
  position: [-10.0, -10.0]
target:
  motion:
    type: time_varying_heading
    start: [160.0, 160.0]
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
  rate: 2.0
  seed: 1
- name: sensor_2
  position: [40.0, -30.0]
  sigma_range: 0.3
  sigma_bearing: 0.004
  rate: 1.0
  seed: 2
- name: sensor_3
  position: [-40.0, 30.0]
  sigma_range: 0.4
  sigma_bearing: 0.003
  rate: 0.5
  seed: 3
guidance: {source: fused, correction_gain: 0.5}
delay: {steps: 2, predictor: true}
