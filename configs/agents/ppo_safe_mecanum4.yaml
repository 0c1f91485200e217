# PPO behind the safety layer on the mecanum4 robot (four mecanum wheels, 45° rollers, a 58 × 38 cm
# box chassis, 12 rad/s wheels): the shipped vectorized recipe of ppo_safe.yaml on another body.
# The safety layer's strategy "margin" (position first) turns the policy's twist into wheel speeds
# within q̇_max that are consistent (in the range of the inverse kinematics), so the four wheels
# never fight. Trained on a mix of the mecanum scenarios (the fast figure-eight, the low-grip
# circle) and the paper's scenarios moved onto the mecanum4 robot (env_kwargs.robot overrides the
# scenarios' robot). Warm start: behaviour cloning of the classical controller with K_r = K_φ = 4,
# then 2.5M steps of PPO, as for ppo_safe.
description: PPO (behaviour-cloning warm start from a K_r = 4 teacher), MLP [64, 64], behind the margin safety layer, vectorized, on the mecanum4 robot
algo: PPO
env_id: OmniTrackSafe-v0
env_kwargs:
  robot: mecanum4
  strategy: margin
  priority: position
  k_r: 4.0
  k_phi: 4.0
train_scenarios: [mecanum_figure_eight, mecanum_low_grip, mecanum_figure_eight, mecanum_low_grip,
                  heading_error, calibration_mismatch, sensor_noise, random_curve]
total_timesteps: 2500000
seed: 0
n_envs: 64
vectorized: true
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]
  activation_fn: tanh
  log_std_init: -2.0      # small exploration: fine-tuning a warm start
hyperparameters:
  learning_rate: 3.0e-4
  n_steps: 256            # x 64 robots = 16384 steps per rollout
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
bc_warmstart_steps: 50000
bc_warmstart_epochs: 20
eval_freq: 250000
eval_episodes: 16
checkpoint_freq: 500000
device: cpu
torch_threads: 1
