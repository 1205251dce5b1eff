# python evaluate.py run=<train.py group=all run directory> [episodes=1000] [mission.methods=[meancrft,iadrl,no_zones]]
#                    [mission.controllers=[learned,recovering,scripted]] [env=fast|paper] [coalition.n_uavs=8] ...
defaults:
  - evaluate_schema
  - env: fast
  - coalition: default
  - logger: csv
  - _self_

run: null          # models and training config of a train.py run (ugv_model.pt, uav_model.pt, config.yaml)
ugv_model: null    # or the two checkpoints
uav_model: null
seed: 0
threads: 1
progress_bar: true
mission:
  episodes: 1000
  methods: [meancrft, iadrl, no_zones]
  controllers: [learned, recovering, scripted]
  recovered_groups: [ugv, uav]   # the groups `recovering` hands to the scripted controller when they stall
  zoning: null
  launch_reach: null    # metres; null: the MEANCRFT methods take off 12 m from their targets (MEANCRFT_LAUNCH_REACH)
  stall_takeover: null  # true: a done coalition group takes over the zone of a stalled one (MethodConfig.stall_takeover)
  media: true

hydra:
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}-evaluate
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
