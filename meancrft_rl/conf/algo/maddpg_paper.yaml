# MADDPG with exactly the paper's hyperparameters (the MADDPGConfig defaults): lr 0.01, gamma 0.99,
# tau 0.01, batch 1024, buffer 10^6, hidden 64-64.
defaults:
  - maddpg_schema
  - _self_

total_timesteps: 1000000
hyperparameters:
  replay_observation_dtype: float16  # storage, not learning: the 10^6-transition buffer of 8 UAVs in under 3 GB (docs/benchmarks.md)
