# MAPPO with exactly the paper's hyperparameters (the MAPPOConfig defaults): lr 7e-4, 10 epochs,
# GAE lambda 0.95, gamma 0.99, clip 10, tanh, final-layer gain 0.01, PopArt value normalisation.
defaults:
  - mappo_schema
  - _self_

total_timesteps: 3000000
