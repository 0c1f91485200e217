# TD3 from scratch (no warm start) for the reference results (configs/sweeps/reference.yaml):
# td3_safe.yaml's hyperparameters (Gaussian exploration noise 0.1), on 16 robots of the batched
# env split among the training scenarios, 4 gradient steps per 16 env steps, as SAC.
description: TD3 from scratch, MLP [64, 64], vectorized (16 robots), trained on the scenario mix
algo: TD3
env_id: OmniTrackSafe-v0
env_kwargs: {}
train_scenarios: [paper_circle, figure_eight_fast, heading_error, calibration_mismatch,
                  sensor_noise, random_curve]
total_timesteps: 200000
seed: 0
n_envs: 16
vectorized: true
policy: MlpPolicy
policy_kwargs:
  net_arch: [64, 64]
  activation_fn: relu
hyperparameters:
  learning_rate: 1.0e-3
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.98
  train_freq: 1
  gradient_steps: 4
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
action_noise_sigma: 0.1
eval_freq: 20000
eval_episodes: 12
checkpoint_freq: 40000
device: cpu
torch_threads: 1
