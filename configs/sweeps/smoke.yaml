# A sweep to try agents.sweep with (and the tests' sweep): PPO behind the safety layer, trained
# from scratch for 4096 steps, 2 learning rates x 2 seeds = 4 trials of 1 CPU each. On 2 cores
# (python -m agents.sweep configs/sweeps/smoke.yaml --cpus 2) it takes about 2 minutes, most of
# it each trial's process starting (imports, loading the compiled kernels) and evaluating.
name: smoke
description: PPO from scratch behind the margin safety layer, 4096 steps per trial; learning rate x seed
configs:
  - config: configs/agents/ppo_safe.yaml
    total_timesteps: 4096
    set:
      - bc_warmstart_steps=0          # from scratch: no behaviour-cloning warm start
      - policy_kwargs.log_std_init=0.0
set:
  - n_envs=8                          # one robot per training scenario of ppo_safe.yaml
  - hyperparameters.n_steps=64        # 8 x 64 = 512 steps per rollout
  - hyperparameters.batch_size=256
  - hyperparameters.n_epochs=2
  - eval_freq=2048
  - eval_episodes=2
  - checkpoint_freq=2048
grid:
  hyperparameters.learning_rate: [3.0e-4, 1.0e-3]
seeds: [0, 1]
evaluation:
  scenarios: [paper_circle]
  seeds: [1000, 1001]
