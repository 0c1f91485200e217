"""Programs on top of omni_gym: train, evaluate and the leaderboard (stable-baselines3).

The programs (``python -m agents.<name>``, each with ``main(argv)``):

- :mod:`agents.train`: train one agent from a YAML config into a run folder;
- :mod:`agents.evaluate`: evaluate a classical entry or a trained model on scenarios;
- :mod:`agents.leaderboard`: run every leaderboard entry on every scenario, write the tables
  (``--readme README.md``: also publish them to the README);
- :mod:`agents.readme`: render the README's results sections from the committed results files.

The modules they share, by job:

- configuration: :mod:`agents.config_checks` (``ConfigError`` and the field checks),
  :mod:`agents.yaml_io` (YAML reading and writing, ``--set`` overrides),
  :mod:`agents.sb3_introspection` (algorithm classes, hyperparameters and policy options
  checked against stable-baselines3's signatures), :mod:`agents.agent_config`
  (``AgentConfig``), :mod:`agents.leaderboard_config` (``LeaderboardConfig`` and its entries);
- command line and files: :mod:`agents.cli` (one-line errors, argparse types),
  :mod:`agents.paths` (configs and models from the working directory or the shipped files,
  output folders), :mod:`agents.csv_files`;
- training: :mod:`agents.training_envs` (single envs and scenario mixtures),
  :mod:`agents.vec_env` (the batched training env), :mod:`agents.warm_start` (behaviour
  cloning of the classical controller), :mod:`agents.learning_curve`,
  :mod:`agents.run_folder` (what a run writes; refusing to mix runs; export);
- evaluation: :mod:`agents.model_loading` (trained models and their spaces),
  :mod:`agents.entries` (an entry's env, policy and evaluation), :mod:`agents.plots`,
  :mod:`agents.leaderboard_tables` (the leaderboard's tables and number formats).
"""
