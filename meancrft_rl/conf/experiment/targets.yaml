# @package _global_
# Paper figure "varying the number of targets": 4-12 targets, 2 UGVs + 8 UAVs, R = 25 m.
#   python evaluate.py +experiment=targets run=<train.py run directory>
# Its points run in parallel, one per core (joblib; hydra.launcher.n_jobs=1 runs them in series).
defaults:
  - override /hydra/launcher: joblib   # n_jobs -1: one job per core
  - override /env: paper
  - override /coalition: default

experiment: targets   # evaluate.py only: train.py has no such key and refuses the preset
mission:
  methods: [meancrft, meancrft_plus, iadrl, no_zones]

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      env.mission.n_targets: 4,6,8,10,12
  callbacks:
    experiment_figure:
      _target_: meancrft_rl.cli.experiments.ExperimentFigure
      name: targets
      x: env.mission.n_targets
      xlabel: number of targets
      title: Varying the number of targets (2 UGVs + 8 UAVs, R = 25 m)
