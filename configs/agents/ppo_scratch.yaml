# PPO from scratch (no warm start) for the reference results (configs/sweeps/reference.yaml):
# stable-baselines3's PPO defaults except a rollout of 256 steps x 64 robots, minibatches of
# 1024 and 5 epochs (what the issue's from-scratch trial used), on the batched env, the robots
# split among the training scenarios. env_id is set by the sweep's grid; the default here is
# the safety layer with its default strategy (paper, position first).
description: PPO from scratch, MLP [64, 64], vectorized (64 robots), trained on the scenario mix
algo: PPO
env_id: OmniTrackSafe-v0
env_kwargs: {}
train_scenarios: [paper_circle, figure_eight_fast, heading_error, calibration_mismatch,
                  sensor_noise, random_curve]
total_timesteps: 1000000
seed: 0
n_envs: 64
vectorized: true
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]
  activation_fn: tanh
hyperparameters:
  n_steps: 256            # x 64 robots = 16384 steps per rollout
  batch_size: 1024
  n_epochs: 5
eval_freq: 100000
eval_episodes: 12
checkpoint_freq: 200000
device: cpu
torch_threads: 1
