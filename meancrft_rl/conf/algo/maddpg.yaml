# MADDPG (paper Algorithm 3) with the settings that learn the training tasks on 2 cores
# (docs/benchmarks.md); algo=maddpg_paper keeps the paper's values. Every hyperparameter is a field of
# meancrft_rl.algos.MADDPGConfig (docs/algorithms.md); override any, e.g. algo.hyperparameters.batch_size=512,
# or for one stage only, e.g. algo.group_hyperparameters.uav.gradient_steps=4.
defaults:
  - maddpg_schema
  - _self_

total_timesteps: 3000000   # env frames per stage (a top-level total_timesteps= overrides it)
hyperparameters:
  actor_lr: 0.001          # the paper's 0.01 saturates the tanh actor on these tasks
  critic_lr: 0.001
  critic: agent_centric    # one Q network shared by the agents, own observation and action first
  hidden: [128, 128]       # with the two lines above: what learns the UGV task (docs/benchmarks.md)
  actor_param_penalty: 0.001  # keeps the actor off the flat part of the tanh (MADDPG reference code; not ablated)
group_hyperparameters:     # changes for one stage, on top of `hyperparameters`
  uav:
    batch_size: 512        # cheaper updates, so the stage's frames fit its time (docs/benchmarks.md)
