# MAPPO (paper Algorithm 4) with the settings that learn the training tasks on 2 cores
# (docs/benchmarks.md); algo=mappo_paper keeps the paper's values. Every hyperparameter is a field of
# meancrft_rl.algos.MAPPOConfig (docs/algorithms.md); override any, e.g. algo.hyperparameters.epochs=10,
# or for one stage only, e.g. +algo.group_hyperparameters.ugv.critic=per_agent.
defaults:
  - mappo_schema
  - _self_

total_timesteps: 3000000   # env frames per stage (a top-level total_timesteps= overrides it)
group_total_timesteps:     # per-stage budgets, on top of total_timesteps
  uav: 6000000             # with 3M, some seeds' UAVs hover at the landing (docs/results.md)
hyperparameters:
  lr: 0.001                # the paper's 7e-4 learned slower in the prototype
  epochs: 4                # the paper's 10 costs 2.5x the time per frame for no gain here
group_hyperparameters:     # changes for one stage, on top of `hyperparameters`
  uav:
    critic: per_agent      # a value per UAV: its own collisions and landing (docs/benchmarks.md)
