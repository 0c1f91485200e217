# Every published scenario, pinned: its options, episode length and evaluation seeds,
# literally (read by test_scenario_pins.py; sequences are compared as tuples).
#
# A scenario never changes once published (a change gets a new version), so any edit of a
# value in omni_gym/benchmark/scenarios.yaml must come with a version bump and a new entry
# here. The values here are literals, not read from that file: changing a value there fails
# here.

paper_circle-v0:
  episode_steps: 600
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    trajectory: circle
    wheel_speed_limit_rad_s: 8.7
    initial_position_offset_m: [1.5, 1.5]
    initial_heading_offset_rad: [1.5707963267948966, 1.5707963267948966]

figure_eight_fast-v0:
  episode_steps: 540
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    trajectory: figure_eight
    trajectory_kwargs: {amplitude_m: 0.6, angular_speed_rad_s: 0.2388}
    initial_position_offset_m: [0.1, 0.3]
    initial_heading_offset_rad: [0.0, 0.3]

heading_error-v0:
  episode_steps: 400
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    trajectory: circle_rotating
    initial_position_offset_m: [0.0, 0.2]
    initial_heading_offset_rad: [2.5, 3.0]

calibration_mismatch-v0:
  episode_steps: 400
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    trajectory: circle_rotating
    model_wheel_radius_scale: 1.04
    model_wheel_distance_scale: 0.96
    initial_position_offset_m: [0.3, 1.0]
    initial_heading_offset_rad: [0.0, 1.5707963267948966]

sensor_noise-v0:
  episode_steps: 400
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    trajectory: circle
    pose_noise_std_m: 0.005
    pose_noise_bias_m: 0.015
    heading_noise_std_rad: 0.01
    initial_position_offset_m: [0.3, 1.0]
    initial_heading_offset_rad: [0.0, 1.5707963267948966]

random_curve-v0:
  episode_steps: 400
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    trajectory: random_curve
    initial_position_offset_m: [0.2, 0.5]
    initial_heading_offset_rad: [0.0, 0.5]

mecanum_figure_eight-v0:
  episode_steps: 560
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    robot: mecanum4
    trajectory: figure_eight
    trajectory_kwargs: {amplitude_m: 0.6, angular_speed_rad_s: 0.225}
    initial_position_offset_m: [0.1, 0.3]
    initial_heading_offset_rad: [0.0, 0.3]

omni4_heading_error-v0:
  episode_steps: 400
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    robot: omni4
    trajectory: circle_rotating
    initial_position_offset_m: [0.0, 0.2]
    initial_heading_offset_rad: [2.5, 3.0]

mecanum_low_grip-v0:
  episode_steps: 600
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    robot: mecanum4
    trajectory: circle
    initial_position_offset_m: [1.5, 1.5]
    initial_heading_offset_rad: [1.5707963267948966, 1.5707963267948966]
    physics: {friction_coefficient: 0.3}

sharp_corners-v0:
  episode_steps: 640
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    trajectory: rounded_square
    trajectory_kwargs: {half_side_m: 0.8, corner_radius_m: 0.02, speed_m_s: 0.2}
    initial_position_offset_m: [0.1, 0.3]
    initial_heading_offset_rad: [0.0, 0.3]

low_grip-v0:
  episode_steps: 600
  eval_seeds: [1000, 1001, 1002, 1003, 1004]
  env_kwargs:
    trajectory: circle
    wheel_speed_limit_rad_s: 8.7
    initial_position_offset_m: [1.5, 1.5]
    initial_heading_offset_rad: [1.5707963267948966, 1.5707963267948966]
    physics: {friction_coefficient: 0.25}
