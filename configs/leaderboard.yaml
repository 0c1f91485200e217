# The leaderboard: every entry runs on every scenario over the scenario's evaluation seeds.
# Classical entries: the paper's controller (eqs. 30-33 / 36-39, K_r = 1, K_phi = 2) with one
# saturation strategy and priority, on OmniTrack-v0 (its command already fits the limit, except
# that `clip` clips each wheel). Model entries: a trained model (models/<name>/model.zip +
# config.yaml) on its training env, with its training interface options.
# The last three run on the four-wheel robots (omni4, mecanum4): the classical entries run on
# every scenario, a model only on the scenarios of the robot it was trained on.
scenarios: [paper_circle, figure_eight_fast, heading_error, calibration_mismatch, sensor_noise,
            random_curve, mecanum_figure_eight, omni4_heading_error, mecanum_low_grip,
            sharp_corners, low_grip]
seeds: null          # null: each scenario's own evaluation seeds
deterministic: true
fig2:                # the paper's Fig. 2 layout: position vs heading priority on its circle
  scenario: paper_circle
  seed: 1000
  entries: [paper/position, paper/heading]
entries:
  - {name: paper/position, kind: classical, strategy: paper, priority: position}
  - {name: paper/heading, kind: classical, strategy: paper, priority: heading}
  - {name: clip/position, kind: classical, strategy: clip, priority: position}
  - {name: clip/heading, kind: classical, strategy: clip, priority: heading}
  - {name: uniform/position, kind: classical, strategy: uniform, priority: position}
  - {name: uniform/heading, kind: classical, strategy: uniform, priority: heading}
  - {name: margin/position, kind: classical, strategy: margin, priority: position}
  - {name: margin/heading, kind: classical, strategy: margin, priority: heading}
  - {name: sns/position, kind: classical, strategy: sns, priority: position}
  - {name: sns/heading, kind: classical, strategy: sns, priority: heading}
  # The same controller with retuned gains: the bar a learned entry must clear to claim more
  # than better gains (the learned safe entries imitate this teacher before fine-tuning).
  - {name: margin/position K4, kind: classical, strategy: margin, priority: position, env_kwargs: {k_r: 4.0, k_phi: 4.0}, description: "K_r = K_phi = 4"}
  - {name: margin/heading K4, kind: classical, strategy: margin, priority: heading, env_kwargs: {k_r: 4.0, k_phi: 4.0}, description: "K_r = K_phi = 4"}
  # The same controllers certified against the wheels' reachable box of each period (issue 11:
  # torque, inertia and traction, wheel_accel_limit_rad_s2 = auto). They run on the residual
  # env with a zero residual, whose command is the controller's certificate in the box.
  - {name: paper/position box, kind: classical, strategy: paper, priority: position, env_id: OmniTrackResidual-v0, env_kwargs: {wheel_accel_limit_rad_s2: auto}, description: "in the acceleration box"}
  - {name: paper/heading box, kind: classical, strategy: paper, priority: heading, env_id: OmniTrackResidual-v0, env_kwargs: {wheel_accel_limit_rad_s2: auto}, description: "in the acceleration box"}
  - {name: margin/position box, kind: classical, strategy: margin, priority: position, env_id: OmniTrackResidual-v0, env_kwargs: {wheel_accel_limit_rad_s2: auto}, description: "in the acceleration box"}
  - {name: margin/heading box, kind: classical, strategy: margin, priority: heading, env_id: OmniTrackResidual-v0, env_kwargs: {wheel_accel_limit_rad_s2: auto}, description: "in the acceleration box"}
  - {name: sns/position box, kind: classical, strategy: sns, priority: position, env_id: OmniTrackResidual-v0, env_kwargs: {wheel_accel_limit_rad_s2: auto}, description: "in the acceleration box"}
  - {name: sns/heading box, kind: classical, strategy: sns, priority: heading, env_id: OmniTrackResidual-v0, env_kwargs: {wheel_accel_limit_rad_s2: auto}, description: "in the acceleration box"}
  - {name: ppo_direct, kind: model, model: models/ppo_direct, description: "PPO, plain env (actuators clip)"}
  - {name: ppo_safe, kind: model, model: models/ppo_safe, description: "PPO behind the safety layer"}
  - {name: sac_safe, kind: model, model: models/sac_safe, description: "SAC behind the safety layer"}
  - {name: ppo_residual, kind: model, model: models/ppo_residual, description: "PPO residual on the classical controller"}
  - {name: ppo_safe_mecanum4, kind: model, model: models/ppo_safe_mecanum4, description: "PPO behind the safety layer, trained on mecanum4"}
