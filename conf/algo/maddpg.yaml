# MADDPG (paper Algorithm 3) with the settings that learn the training tasks on 2 cores
# (docs/benchmarks.md); algo=maddpg_paper keeps the paper's values. Every hyperparameter is a field of
# meancrft_rl.algos.MADDPGConfig (docs/algorithms.md); override any, e.g. algo.hyperparameters.batch_size=512.
defaults:
  - maddpg_schema
  - _self_

total_timesteps: 1000000   # env frames per stage (a top-level total_timesteps= overrides it)
hyperparameters:
  actor_lr: 0.001          # the paper's 0.01 saturates the tanh actor on these tasks
  critic_lr: 0.001
