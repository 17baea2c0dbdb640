# Feng et al. 2018, Example 6.1, Figure 2: no sensor noise, target on a circle
# (clockwise), v_R = -2.55 < 0, capture with law (26).
# The paper's target start (50, 50) is the chosen centre (40, 50) + radius 10 at initial_phase 0.
name: 6.1cw
description: 'Example 6.1 (Fig. 2): noise-free, clockwise circle, v_R = -2.55, law (26)'
sample_time: 0.1
duration: 300.0
capture_radius: 0.5
observer:
  position: [-5.0, -5.0]
target:
  motion:
    type: circle
    centre: [40.0, 50.0]
    radius: 10.0
    initial_phase: 0.0
    clockwise: true
    speed: 1.0
  process_noise_std: 0.3
robot:
  start: [0.0, 0.0]
  speed: -2.55
  process_noise_std: 1.0
sensors:
- name: sensor_1
  position: [-5.0, -5.0]
  sigma_range: 0.0
  sigma_bearing: 0.0
  seed: 1
- name: sensor_2
  position: [45.0, -25.0]
  sigma_range: 0.0
  sigma_bearing: 0.0
  seed: 2
estimation: {initial_velocity_std: 10.0, min_sigma_range: 0.01, min_sigma_bearing: 0.0001,
             innovation_gate: 0.0, fusion: scalar, target_model: ncv, robot_model: ncv,
             health_window: 0,
             delay_compensation: full, noise_window: 0,
             converted_within: 0.0}
guidance: {source: fused, correction_gain: 0.5}
delay: {steps: 0, predictor: true}
# Where each value comes from: the paper (Section 6) or chosen here.
provenance:
  name: chosen
  description: chosen
  sample_time: chosen
  duration: chosen
  capture_radius: chosen
  observer.position: paper
  target.motion.type: paper
  target.motion.centre: chosen
  target.motion.radius: chosen
  target.motion.initial_phase: chosen
  target.motion.clockwise: paper
  target.motion.speed: chosen
  target.process_noise_std: chosen
  robot.start: paper
  robot.speed: paper
  robot.process_noise_std: chosen
  sensors: chosen
  estimation.initial_velocity_std: chosen
  estimation.min_sigma_range: chosen
  estimation.min_sigma_bearing: chosen
  estimation.innovation_gate: chosen
  estimation.fusion: paper
  estimation.target_model: paper
  estimation.robot_model: paper
  estimation.health_window: paper
  estimation.delay_compensation: paper
  estimation.noise_window: paper
  estimation.converted_within: paper
  guidance.source: paper
  guidance.correction_gain: chosen
  delay.steps: paper
  delay.predictor: chosen
