# The project's own hard case (not in the paper): a target that zig-zags through sharp turns.
# Seven 15 m legs heading alternately 120 and 240 degrees (120-degree turns, one every 5 s),
# from [150, 150] to [97.5, 162.99]; each corner is rounded by an arc of radius 4 m (a turn
# rate of 0.75 rad/s at 3 m/s, 2.25 m/s^2 of lateral acceleration) drawn as chords of at most
# 10 degrees, so the turns are sharp but a vehicle could fly them. Past the last waypoint the
# target goes straight on. Every value is chosen here; the estimator is the project's default,
# untuned: the file has no estimation section.
name: hard_zigzag
description: 'Own hard case: a target zig-zagging through 120-degree turns every 5 s, two sensors'
sample_time: 0.1
duration: 120.0
capture_radius: 2.0
observer:
  position: [-10.0, -10.0]
target:
  motion:
    type: waypoints
    points: [[150.00, 150.00], [145.96, 156.99], [145.60, 157.52], [145.15, 157.98],
             [144.64, 158.37], [144.07, 158.67], [143.46, 158.87], [142.82, 158.98],
             [142.18, 158.98], [141.54, 158.87], [140.93, 158.67], [140.36, 158.37],
             [139.85, 157.98], [139.40, 157.52], [139.04, 156.99], [138.46, 156.00],
             [138.10, 155.47], [137.65, 155.01], [137.14, 154.62], [136.57, 154.32],
             [135.96, 154.12], [135.32, 154.01], [134.68, 154.01], [134.04, 154.12],
             [133.43, 154.32], [132.86, 154.62], [132.35, 155.01], [131.90, 155.47],
             [131.54, 156.00], [130.96, 156.99], [130.60, 157.52], [130.15, 157.98],
             [129.64, 158.37], [129.07, 158.67], [128.46, 158.87], [127.82, 158.98],
             [127.18, 158.98], [126.54, 158.87], [125.93, 158.67], [125.36, 158.37],
             [124.85, 157.98], [124.40, 157.52], [124.04, 156.99], [123.46, 156.00],
             [123.10, 155.47], [122.65, 155.01], [122.14, 154.62], [121.57, 154.32],
             [120.96, 154.12], [120.32, 154.01], [119.68, 154.01], [119.04, 154.12],
             [118.43, 154.32], [117.86, 154.62], [117.35, 155.01], [116.90, 155.47],
             [116.54, 156.00], [115.96, 156.99], [115.60, 157.52], [115.15, 157.98],
             [114.64, 158.37], [114.07, 158.67], [113.46, 158.87], [112.82, 158.98],
             [112.18, 158.98], [111.54, 158.87], [110.93, 158.67], [110.36, 158.37],
             [109.85, 157.98], [109.40, 157.52], [109.04, 156.99], [108.46, 156.00],
             [108.10, 155.47], [107.65, 155.01], [107.14, 154.62], [106.57, 154.32],
             [105.96, 154.12], [105.32, 154.01], [104.68, 154.01], [104.04, 154.12],
             [103.43, 154.32], [102.86, 154.62], [102.35, 155.01], [101.90, 155.47],
             [101.54, 156.00], [97.50, 162.99]]
    speed: 3.0
  process_noise_std: 2.5
robot:
  start: [0.0, 0.0]
  speed: 9.0
  process_noise_std: 1.0
sensors:
- name: sensor_1
  position: [-10.0, -10.0]
  sigma_range: 0.5
  sigma_bearing: 0.005
  seed: 1
- name: sensor_2
  position: [60.0, -20.0]
  sigma_range: 0.3
  sigma_bearing: 0.01
  seed: 2
guidance: {source: fused, correction_gain: 3.0}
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
  target.motion.points: chosen
  target.motion.speed: chosen
  target.process_noise_std: chosen
  robot.start: chosen
  robot.speed: chosen
  robot.process_noise_std: chosen
  sensors: chosen
  guidance.source: chosen
  guidance.correction_gain: chosen
  delay.steps: chosen
  delay.predictor: chosen
