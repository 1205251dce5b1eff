# MAPPO (paper Algorithm 4). Every hyperparameter is a field of meancrft_rl.algos.MAPPOConfig, whose
# defaults are the paper's (docs/algorithms.md); override any, e.g. algo.hyperparameters.epochs=4.
defaults:
  - mappo_schema
  - _self_

total_timesteps: 2000000   # env frames per stage (a top-level total_timesteps= overrides it)
