# @package _global_
# The paper's whole system, wherever the paper specifies it (docs/paper.md lists what it leaves
# open and the choice made): its environment table (env=paper), targets placed uniformly over the
# 2000 m world, rewards r1-r7 alone (RewardConfig.paper()), the algorithm table
# (conf/algo_preset/<algo>_paper.yaml: MADDPGConfig.paper(), MAPPOConfig.paper()) and 1,000
# evaluation episodes. `meancrft` in every report is the paper's method either way.
#   python train.py preset=paper algo=maddpg
#   python evaluate.py run=<that run> preset=paper
defaults:
  - override /env: paper

env:
  ugv:
    reward: &paper_reward    # RewardConfig.paper() (tests/test_paper_preset.py pins it)
      progress_coef: 0.0     # no progress shaping
      lost_penalty: 0.0      # no extra penalty for a lost UAV
      collision_penalty: 0.0 # a real collision pays the maximum danger penalty and nothing more
      uav_target_term: closest   # r4: each aerial target's distance to its closest UAV
  uav:
    reward: *paper_reward
  mission:
    target_placement: uniform
mission:
  episodes: 1000
preset: paper
