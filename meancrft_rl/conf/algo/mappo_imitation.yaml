# The mappo preset whose UGV policy also imitates the library's scripted controller at first
# (MAPPOConfig.imitation_coef): the weight of the imitation loss goes from 1 to 0 over the UGV
# stage's first 2M frames, then the RL loss trains alone; it lifts MAPPO's success on the UGV
# benchmark task (docs/benchmarks.md). The UAV stage does not imitate: UAVs that did lost more
# UAVs in the mission (benchmarks/mission_learned.py).
defaults:
  - mappo
  - _self_

group_hyperparameters:
  ugv:
    imitation_coef: 1.0
