# @package _global_
# Paper figure "varying the coalition": UGV-UAV mixes 1-1, 2-6, 2-8, 3-6, 3-8, 4-8 with 10 targets, R = 25 m.
#   python evaluate.py +experiment=mixes run=<train.py run directory>
# Its points run in parallel, one per core (joblib; hydra.launcher.n_jobs=1 runs them in series).
defaults:
  - override /hydra/launcher: joblib   # n_jobs -1: one job per core
  - override /env: paper

experiment: mixes   # evaluate.py only: train.py has no such key and refuses the preset
mission:
  methods: [meancrft, meancrft_plus, iadrl, no_zones]

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      coalition: mix_1_1,mix_2_6,mix_2_8,mix_3_6,mix_3_8,mix_4_8
  callbacks:
    experiment_figure:
      _target_: meancrft_rl.cli.experiments.ExperimentFigure
      name: mixes
      x: [coalition.n_ugvs, coalition.n_uavs]
      xlabel: UGVs-UAVs
      title: Varying the coalition (10 targets, R = 25 m)
