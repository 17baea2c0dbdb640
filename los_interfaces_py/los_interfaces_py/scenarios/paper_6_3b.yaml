# Feng et al. 2018, Example 6.3, Figure 6: two noisy sensors, scalar-weighted fusion EKF,
# v_R = -10.3, v_T = 1.52, law (26). The paper gives only the speeds; the rest is chosen.
name: 6.3b
description: 'Example 6.3 (Fig. 6): two noisy sensors fused, v_R = -10.3, v_T = 1.52, law (26)'
sample_time: 0.1
duration: 300.0
capture_radius: 2.0
observer:
  position: [-10.0, -10.0]
target:
  motion:
    type: time_varying_heading
    start: [160.0, 160.0]
    speed: 1.52
    heading0: 2.5
    amplitude: 0.8
    angular_frequency: 0.1
    heading_rate: 0.0
  process_noise_std: 0.2
robot:
  start: [0.0, 0.0]
  speed: -10.3
  process_noise_std: 1.0
sensors:
- name: sensor_1
  position: [-10.0, -10.0]
  sigma_range: 2.0
  sigma_bearing: 0.01
  seed: 1
- name: sensor_2
  position: [40.0, -30.0]
  sigma_range: 1.0
  sigma_bearing: 0.02
  seed: 2
# The paper's estimator (scalar, ncv, ncv, no gate), which the bags replay.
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
  observer.position: chosen
  target.motion.type: chosen
  target.motion.start: chosen
  target.motion.speed: paper
  target.motion.heading0: chosen
  target.motion.amplitude: chosen
  target.motion.angular_frequency: chosen
  target.motion.heading_rate: chosen
  target.process_noise_std: chosen
  robot.start: chosen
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
