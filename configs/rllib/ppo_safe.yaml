# RLlib PPO from scratch behind the safety layer (OmniTrackSafe-v0 with its default options:
# strategy "paper", position first), on the native vector env: one env runner, the driver
# itself, steps 64 robots as one batch. 64 x 128 = 8192 env steps per iteration; SB3-like PPO
# settings (5 epochs of minibatches of 1024, lr 3e-4, MLP [64, 64] with a separate value net).
# python -m agents.rllib_train configs/rllib/ppo_safe.yaml --out runs/rllib_ppo_safe
description: RLlib PPO from scratch, MLP [64, 64], OmniTrackSafe-v0 defaults, 64 batched robots
env_id: OmniTrackSafe-v0
env_kwargs: {}
total_timesteps: 409600   # 50 iterations, a few minutes on 2 cores
seed: 0
num_env_runners: 0
num_envs_per_env_runner: 64
rollout_fragment_length: 128
torch_threads: 1
model:
  fcnet_hiddens: [64, 64]
  fcnet_activation: tanh
  vf_share_layers: false
hyperparameters:
  lr: 3.0e-4
  gamma: 0.99
  lambda_: 0.95
  clip_param: 0.2
  vf_clip_param: 100.0
  vf_loss_coeff: 0.5
  entropy_coeff: 0.0
  grad_clip: 0.5
  num_epochs: 5
  minibatch_size: 1024
