# MADDPG (paper Algorithm 3). Every hyperparameter is a field of meancrft_rl.algos.MADDPGConfig, whose
# defaults are the paper's (docs/algorithms.md); override any, e.g. algo.hyperparameters.batch_size=512.
defaults:
  - maddpg_schema
  - _self_

total_timesteps: 1000000   # env frames per stage (a top-level total_timesteps= overrides it)
