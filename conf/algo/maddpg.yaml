# MADDPG (paper Algorithm 3) with the settings that learn the training tasks on 2 cores
# (docs/benchmarks.md); algo=maddpg_paper keeps the paper's values. Every hyperparameter is a field of
# meancrft_rl.algos.MADDPGConfig (docs/algorithms.md); override any, e.g. algo.hyperparameters.batch_size=512,
# or for one stage only, e.g. algo.group_hyperparameters.uav.gradient_steps=4.
defaults:
  - maddpg_schema
  - _self_

total_timesteps: 3000000   # env frames per stage (a top-level total_timesteps= overrides it); 1.5M: docs/results.md
hyperparameters:
  actor_lr: 0.001          # the paper's 0.01 saturates the tanh actor on these tasks
  critic_lr: 0.001
group_hyperparameters:     # changes for one stage, on top of `hyperparameters` (docs/benchmarks.md, "MADDPG on the UAV task")
  uav:
    critic: agent_centric  # one Q network shared by the UAVs, own observation and action first (multi_head 64-64: 0.000)
    hidden: [128, 128]
    actor_param_penalty: 0.001  # keeps the actor off the flat part of the tanh (MADDPG reference code; not ablated)
    batch_size: 512        # cheaper updates: 2,900 frames/s instead of 1,800, so 14 minutes hold 2.4M frames
