# The published benchmark scenarios, read by omni_gym.benchmark.scenarios.
#
# Each entry: version, description, env_kwargs (keyword arguments of the OmniTrack envs, every
# key a field of omni_gym.envs.config.EnvConfig) and, where they differ from the defaults,
# episode_steps (400) and eval_seeds (1000-1004). Sequences are read as tuples.
#
# A scenario never changes once published: a change gets a new version, and
# tests/benchmark/test_scenario_pins.py pins every value below.
#
# Angles in rad: 1.5707963267948966 is π/2.

paper_circle:
  version: v0
  description: >-
    The paper's experiment (Fig. 2): unit circle at 0.15 rad/s with constant heading,
    q̇_max = 8.7 rad/s, started 1.5 m off with a 90° heading error, so the feedback tasks
    saturate at the start.
  episode_steps: 600
  env_kwargs: &paper_circle
    trajectory: circle
    # The paper's wheel-speed limit, Section V.
    wheel_speed_limit_rad_s: 8.7
    initial_position_offset_m: [1.5, 1.5]
    initial_heading_offset_rad: [1.5707963267948966, 1.5707963267948966]

# The figure-eight's angular speed is chosen so that the peak position feed-forward wheel
# speed, the left side of eq. (28), is 0.90 of its bound q̇_max / 2 (checked in
# tests/benchmark/test_scenarios.py with FigureEight.feasibility); one lap takes 26.3 s.
figure_eight_fast:
  version: v0
  description: >-
    Figure-eight (0.6 m, one lap in 26 s) whose position feed-forward takes 90 % of the bound
    q̇_max/2 of eq. (28); little capacity is left for feedback.
  episode_steps: 540
  env_kwargs:
    trajectory: figure_eight
    trajectory_kwargs: {amplitude_m: 0.6, angular_speed_rad_s: 0.2388}
    initial_position_offset_m: [0.1, 0.3]
    initial_heading_offset_rad: [0.0, 0.3]

heading_error:
  version: v0
  description: >-
    Circle with a rotating heading (0.5 rad/s), started near the reference but 2.5-3.0 rad off
    in heading: the heading tasks saturate.
  env_kwargs:
    trajectory: circle_rotating
    initial_position_offset_m: [0.0, 0.2]
    initial_heading_offset_rad: [2.5, 3.0]

calibration_mismatch:
  version: v0
  description: >-
    Circle with a rotating heading; the controller's model has a wheel radius 4 % too large
    and a wheel distance 4 % too small, the cause the paper gives for its steady tracking
    error.
  env_kwargs:
    trajectory: circle_rotating
    model_wheel_radius_scale: 1.04
    model_wheel_distance_scale: 0.96
    initial_position_offset_m: [0.3, 1.0]
    initial_heading_offset_rad: [0.0, 1.5707963267948966]

sensor_noise:
  version: v0
  description: >-
    The paper's circle with its laser figures: white position noise σ = 5 mm, a constant bias
    up to ±15 mm per axis per episode, heading noise σ = 0.01 rad (our choice; the paper gives
    no figure).
  env_kwargs:
    trajectory: circle
    pose_noise_std_m: 0.005
    pose_noise_bias_m: 0.015
    heading_noise_std_rad: 0.01
    initial_position_offset_m: [0.3, 1.0]
    initial_heading_offset_rad: [0.0, 1.5707963267948966]

random_curve:
  version: v0
  description: >-
    A smooth random curve (peak 0.2 m/s, 0.3 rad/s) drawn from the env's rng at each reset, so
    the seed fixes the curve.
  env_kwargs:
    trajectory: random_curve
    initial_position_offset_m: [0.2, 0.5]
    initial_heading_offset_rad: [0.0, 0.5]

# The same 0.6 m figure-eight on mecanum4, at the speed whose peak position feed-forward is
# again 0.90 of q̇_max / 2 (6 rad/s for its 12 rad/s wheels); one lap takes 27.9 s.
mecanum_figure_eight:
  version: v0
  description: >-
    The fast figure-eight on the mecanum4 robot: its position feed-forward takes 90 % of the
    bound q̇_max/2 of eq. (28) for that robot's 12 rad/s wheels.
  episode_steps: 560
  env_kwargs:
    robot: mecanum4
    trajectory: figure_eight
    trajectory_kwargs: {amplitude_m: 0.6, angular_speed_rad_s: 0.225}
    initial_position_offset_m: [0.1, 0.3]
    initial_heading_offset_rad: [0.0, 0.3]

omni4_heading_error:
  version: v0
  description: >-
    heading_error on the four-wheel omni robot: started near the rotating-heading circle but
    2.5-3.0 rad off in heading, so the heading tasks saturate.
  env_kwargs:
    robot: omni4
    trajectory: circle_rotating
    initial_position_offset_m: [0.0, 0.2]
    initial_heading_offset_rad: [2.5, 3.0]

# Friction coefficient 0.3: a dusty or polished floor.
mecanum_low_grip:
  version: v0
  description: >-
    The paper's circle and start (1.5 m off, 90° heading error) on mecanum4 on a floor with
    μ = 0.3: the wheels' grip, not only their speed, is scarce, and inconsistent (clipped)
    wheel speeds make the wheels fight and slip.
  episode_steps: 600
  env_kwargs:
    robot: mecanum4
    trajectory: circle
    initial_position_offset_m: [1.5, 1.5]
    initial_heading_offset_rad: [1.5707963267948966, 1.5707963267948966]
    physics: {friction_coefficient: 0.3}

# A square of half-side 0.8 m with corners of radius 2 cm at 0.2 m/s (peak position
# feed-forward 4.0 rad/s, 92 % of eq. (28)'s q̇_max/2). In a corner the reference accelerates
# by v²/r_c = 2 m/s² at once, a feed-forward change of about 2 rad/s per period per wheel, as
# much as the paper robot's wheels gain in one period (a T = 2.1 rad/s).
sharp_corners:
  version: v0
  description: >-
    A square with 2 cm corners at 0.2 m/s: each corner asks for 2 m/s² at once, about what the
    wheels can gain in one period, so the motors' torque limit, not the wheel-speed limit,
    distorts the command.
  episode_steps: 640
  env_kwargs:
    trajectory: rounded_square
    trajectory_kwargs: {half_side_m: 0.8, corner_radius_m: 0.02, speed_m_s: 0.2}
    initial_position_offset_m: [0.1, 0.3]
    initial_heading_offset_rad: [0.0, 0.3]

# Issue 11: at μ = 0.25 the traction, not the motors, limits the paper robot's wheel
# acceleration (20 rad/s² against the motors' 42, see omni_gym.sim.accel).
low_grip:
  version: v0
  description: >-
    The paper's circle and start (1.5 m off, 90° heading error) on paper3 on a floor with
    μ = 0.25: the traction limits the wheels' acceleration to half of what the motors give,
    and a command beyond it makes the wheels slip.
  episode_steps: 600
  env_kwargs:
    <<: *paper_circle
    physics: {friction_coefficient: 0.25}
