algo: PPO
env_id: OmniTrackSafe-v0
env_kwargs:
  robot: mecanum4
  strategy: margin
  priority: position
  k_r: 4.0
  k_phi: 4.0
train_scenarios:
- mecanum_figure_eight
- mecanum_low_grip
- mecanum_figure_eight
- mecanum_low_grip
- heading_error
- calibration_mismatch
- sensor_noise
- random_curve
total_timesteps: 2500000
seed: 0
n_envs: 64
vectorized: true
policy: MlpPolicy
policy_kwargs:
  net_arch:
  - 64
  - 64
  activation_fn: tanh
  log_std_init: -2.0
hyperparameters:
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
action_noise_sigma: null
bc_warmstart_steps: 50000
bc_warmstart_epochs: 20
bc_critic_steps: 0
bc_anchor_coef: 0.0
eval_freq: 250000
eval_episodes: 16
checkpoint_freq: 500000
device: cpu
torch_threads: 1
description: PPO (behaviour-cloning warm start from a K_r = 4 teacher), MLP [64, 64],
  behind the margin safety layer, vectorized, on the mecanum4 robot
