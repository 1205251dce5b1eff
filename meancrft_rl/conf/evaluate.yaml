# python evaluate.py run=<train.py group=all run directory> [episodes=1000] [mission.methods=[meancrft,iadrl,no_zones]]
#                    [mission.controllers=[learned,recovering,scripted]] [env=fast|paper] [coalition.n_uavs=8] ...
defaults:
  - evaluate_schema
  - env: fast
  - coalition: default
  - logger: csv
  - _self_               # before the preset, so that preset=paper can change the keys below
  - preset: learn        # learn | paper: the paper's mission world and 1,000 episodes (docs/paper.md)

run: null          # models and training config of a train.py run (ugv_model.pt, uav_model.pt, config.yaml)
pretrained: null   # or a model shipped with the package: meancrft_rl.zoo.names(), e.g. mappo
ugv_model: null    # or the two checkpoints
uav_model: null
seed: 0
threads: 1
progress_bar: true
mission:
  episodes: 1000
  methods: [meancrft, meancrft_plus, iadrl, no_zones]   # the paper's MEANCRFT, the improved one, the baselines
  controllers: [learned, recovering, scripted]
  recovered_groups: [ugv, uav]   # the groups `recovering` hands to the scripted controller when they stall
  launch_reach: null    # metres; null: meancrft_plus takes off 12 m from its targets (MEANCRFT_LAUNCH_REACH)
  media: true

hydra:
  help:
    app_name: meancrft-evaluate (python evaluate.py)
    template: |-
      ${hydra.help.app_name}: flies MEANCRFT and the baselines (Simplified IADRL, CRFT without
      zones) in the mission world with trained models (run=<train.py run folder>, or ugv_model=
      and uav_model=) and with the scripted controller; writes metrics.json, metrics.csv,
      report.md and media to its run folder. +experiment=targets|mixes|radius runs a paper-figure
      sweep and draws its figure. docs/configuration.md explains every group and key.

        python evaluate.py run=runs/<date>/<time> mission.episodes=1000
        python evaluate.py pretrained=mappo mission.episodes=200             # a shipped model, no training
        python evaluate.py run=runs/<date>/<time> preset=paper               # the paper's world, 1,000 episodes
        python evaluate.py mission.controllers=[scripted] mission.episodes=200
        python evaluate.py +experiment=targets run=runs/<date>/<time> preset=paper  # one job per core

      == Config groups (group=option) ==
      ${config_groups:algo,algo_preset,group}

      == Config (override any key: foo.bar=value) ==
      $CONFIG
  run:
    dir: runs/${now:%Y-%m-%d}/${now:%H-%M-%S}-evaluate
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
