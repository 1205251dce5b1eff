# @package _global_
# Paper figure "varying the radius of zones": R = 10-25 m, 10 targets, 2 UGVs + 8 UAVs.
#   python evaluate.py +experiment=radius run=<train.py run directory>
# Its points run in parallel, one per core (joblib; hydra.launcher.n_jobs=1 runs them in series).
defaults:
  - override /hydra/launcher: joblib   # n_jobs -1: one job per core
  - override /env: paper
  - override /coalition: default

experiment: radius   # evaluate.py only: train.py has no such key and refuses the preset
mission:
  methods: [meancrft, meancrft_plus, iadrl, no_zones]

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      coalition.zone_radius: 10,15,20,25
  callbacks:
    experiment_figure:
      _target_: meancrft_rl.cli.experiments.ExperimentFigure
      name: radius
      x: coalition.zone_radius
      xlabel: zone radius R (m)
      title: Varying the zone radius (10 targets, 2 UGVs + 8 UAVs)
