# The project's own hard case (not in the paper): three sensors of very different quality,
# placement and rate on a turning target. A radar at the observer (precise range, poor
# bearing, 10 Hz), a camera far to the south-east (precise bearing, poor range, 5 Hz) whose
# line of sight crosses the radar's at about 45 degrees, and a coarse beacon to the north
# (poor in both, 2 Hz). No single sensor dominates: the radar's and the camera's error
# ellipses are long in different directions. The target weaves (0.6 rad amplitude, period
# 21 s) about a slow left turn. Every value is chosen here; the estimator is
# the project's default, untuned: the file has no estimation section.
name: hard_unequal_sensors
description: 'Own hard case: radar, camera and beacon of very different quality, placement, rate'
sample_time: 0.1
duration: 150.0
capture_radius: 2.0
observer:
  position: [-10.0, -10.0]
target:
  motion:
    type: time_varying_heading
    start: [150.0, 150.0]
    speed: 2.5
    heading0: 2.5
    amplitude: 0.6
    angular_frequency: 0.3
    heading_rate: 0.05
  process_noise_std: 0.8
robot:
  start: [0.0, 0.0]
  speed: 9.0
  process_noise_std: 1.0
sensors:
- name: radar
  position: [-10.0, -10.0]
  sigma_range: 0.3
  sigma_bearing: 0.02
  rate: 10.0
  seed: 1
- name: camera
  position: [150.0, -20.0]
  sigma_range: 5.0
  sigma_bearing: 0.002
  rate: 5.0
  seed: 2
- name: beacon
  position: [40.0, 200.0]
  sigma_range: 1.5
  sigma_bearing: 0.05
  rate: 2.0
  seed: 3
guidance: {source: fused, correction_gain: 0.5}
delay: {steps: 0, predictor: true}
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
