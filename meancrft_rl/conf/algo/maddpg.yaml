# MADDPG (paper Algorithm 3) with the settings that learn the training tasks on 2 cores
# (docs/benchmarks.md): the MADDPGConfig defaults (actor and critic lr 0.001, the agent-centric
# critic, hidden 128-128, pre-tanh penalty 0.001), which this file does not repeat. preset=paper
# applies the paper's values on top (conf/algo_preset/maddpg_paper.yaml, MADDPGConfig.paper()).
# Every hyperparameter is a field of meancrft_rl.algos.MADDPGConfig (docs/algorithms.md); override any,
# e.g. algo.hyperparameters.batch_size=512, or for one stage only, e.g. algo.group_hyperparameters.uav.gradient_steps=4.
defaults:
  - maddpg_schema
  - _self_

total_timesteps: 3000000   # env frames per stage (a top-level total_timesteps= overrides it)
group_hyperparameters:     # changes for one stage, on top of `hyperparameters`
  uav:
    batch_size: 512        # cheaper updates, so the stage's frames fit its time (docs/benchmarks.md)
