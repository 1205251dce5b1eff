# The maddpg preset whose UGV policy also imitates the library's scripted controller, throughout
# (MADDPGConfig.imitation_coef = imitation_coef_end: a constant weight, as in TD3+BC): MADDPG,
# unlike MAPPO, loses what it imitated once the weight is gone (docs/benchmarks.md). The UAV
# stage does not imitate, as in mappo_imitation.
defaults:
  - maddpg
  - _self_

group_hyperparameters:
  ugv:
    imitation_coef: 10.0
    imitation_coef_end: 10.0
