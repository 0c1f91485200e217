# Reference results from scratch: PPO, SAC and TD3 without a warm start, on the plain env
# (OmniTrack-v0: the actuators clip) and behind the safety layer (OmniTrackSafe-v0, strategy
# paper, position first), 3 seeds each: 3 x 2 x 3 = 18 trials. Each trial's chosen model is
# evaluated on the six leaderboard scenarios with their evaluation seeds (about 30 episodes).
#
#   python -m agents.sweep configs/sweeps/reference.yaml --cpus 2     # about 60-90 minutes
#
# Budgets: the whole sweep is meant to fit in about 90 minutes on 2 cores, so 18 trials run two
# at a time in 9 rounds of about 10 minutes, one core per trial. About 1.5 of those minutes go
# to what is not training (starting the process, the periodic evaluations: 10 x 12 episodes,
# the final 30 episodes, the classical reference), which leaves about 500 s of training each.
# The rates come from one short `agents.train` run of each base config on OmniTrackSafe-v0
# (eval_freq=0, checkpoint_freq=0), measured on this 2-core machine while other jobs kept it
# busy (load average 6-12, so one process got well under a core):
#   PPO 131072 steps in 38.6 s = 3.4k steps/s (load 8.5);  SAC 10000 steps (learning_starts
#   1000) in 72.4 s = 138 steps/s (load 12);  TD3 20000 steps in 32.8 s = 610 steps/s (load 9).
# With one core to itself a process runs about (load / 2) times faster; for PPO that gives the
# 15k steps/s of the issue's own from-scratch run (1M steps in 64 s), which checks the scaling.
# Scaled so, and rounded down for the second trial sharing the machine: PPO about 10k steps/s,
# SAC about 600, TD3 about 2k, so 500 s of training is about PPO 5M, SAC 300k, TD3 1M steps.
# The committed reference results were run with 60 % of those (PPO 3M, SAC 200k, TD3 600k) so
# that the sweep fits beside the other work of one session; docs/reference_results.md gives the
# wall time it took.
# OmniTrack-v0 steps cost about what OmniTrackSafe-v0 steps do (the safety layer is one
# compiled call per step), so both envs get the same budget.
name: reference
description: PPO, SAC and TD3 from scratch (no warm start) on OmniTrack-v0 and OmniTrackSafe-v0, 3 seeds each
configs:
  - config: configs/agents/ppo_scratch.yaml
    total_timesteps: 3000000
    set: [eval_freq=300000, checkpoint_freq=600000]
  - config: configs/agents/sac_scratch.yaml
    total_timesteps: 200000
    set: [eval_freq=20000, checkpoint_freq=40000]
  - config: configs/agents/td3_scratch.yaml
    total_timesteps: 600000
    set: [eval_freq=60000, checkpoint_freq=120000]
set: [eval_episodes=12]
grid:
  env_id: [OmniTrack-v0, OmniTrackSafe-v0]
seeds: [0, 1, 2]
evaluation:
  scenarios: [paper_circle, figure_eight_fast, heading_error, calibration_mismatch,
              sensor_noise, random_curve]
