# The project's own hard case (not in the paper): a long command delay, n = 5 samples of
# T_s = 0.2 s (1 s), compensated by the n-step predictor, on a target that weaves hard
# (heading +-1 rad about a slow right turn, period 31 s, up to 0.25 rad/s), seen by two
# sensors at different rates (5 Hz and 2.5 Hz). Every value is chosen here; the estimator is
# the project's default, untuned: the file has no estimation section.
name: hard_long_delay
description: 'Own hard case: a command delay of n = 5 samples (1 s) on a weaving target'
sample_time: 0.2
duration: 150.0
capture_radius: 2.0
observer:
  position: [-10.0, -10.0]
target:
  motion:
    type: time_varying_heading
    start: [150.0, 150.0]
    speed: 3.0
    heading0: 2.5
    amplitude: 1.0
    angular_frequency: 0.2
    heading_rate: -0.05
  process_noise_std: 0.8
robot:
  start: [0.0, 0.0]
  speed: 9.0
  process_noise_std: 1.0
sensors:
- name: sensor_1
  position: [-10.0, -10.0]
  sigma_range: 0.5
  sigma_bearing: 0.005
  rate: 5.0
  seed: 1
- name: sensor_2
  position: [120.0, -30.0]
  sigma_range: 0.4
  sigma_bearing: 0.006
  rate: 2.5
  seed: 2
guidance: {source: fused, correction_gain: 0.5}
delay: {steps: 5, predictor: true}
# Where each value comes from: all chosen here (this case is not in the paper).
provenance:
  name: chosen
  description: chosen
  sample_time: chosen
  duration: chosen
  capture_radius: chosen
  observer.position: chosen
  target.motion.type: chosen
  target.motion.start: chosen
  target.motion.speed: chosen
  target.motion.heading0: chosen
  target.motion.amplitude: chosen
  target.motion.angular_frequency: chosen
  target.motion.heading_rate: chosen
  target.process_noise_std: chosen
  robot.start: chosen
  robot.speed: chosen
  robot.process_noise_std: chosen
  sensors: chosen
  guidance.source: chosen
  guidance.correction_gain: chosen
  delay.steps: chosen
  delay.predictor: chosen
