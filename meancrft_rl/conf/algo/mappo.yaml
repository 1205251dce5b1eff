# MAPPO (paper Algorithm 4) with the settings that learn the training tasks on 2 cores
# (docs/benchmarks.md): the MAPPOConfig defaults (lr 0.001, 4 epochs, feed-forward networks),
# which this file does not repeat. preset=paper applies the paper's values on top
# (conf/algo_preset/mappo_paper.yaml, MAPPOConfig.paper()). Every hyperparameter is a field of
# meancrft_rl.algos.MAPPOConfig (docs/algorithms.md); override any, e.g. algo.hyperparameters.epochs=10,
# or for one stage only, e.g. +algo.group_hyperparameters.ugv.critic=per_agent.
defaults:
  - mappo_schema
  - _self_

total_timesteps: 1500000   # env frames per stage (a top-level total_timesteps= overrides it)
group_total_timesteps:     # per-stage budgets, on top of total_timesteps
  uav: 4500000             # the default run in 10 minutes on 2 cores (docs/benchmarks.md, "The default run")
hyperparameters:
  frames_per_batch: 16384  # 1,024 envs x 16 steps (env=fast)
group_hyperparameters:     # changes for one stage, on top of `hyperparameters`
  uav:
    critic: per_agent      # a value per UAV: its own collisions and landing (docs/benchmarks.md)
    lr_end: 0.0002         # the learning rate falls linearly to it over the stage's frames
    lr_frames: 4500000
