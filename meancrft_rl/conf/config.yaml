# python train.py [preset=learn|long|paper] [algo=mappo|maddpg|mappo_imitation|maddpg_imitation] [group=ugv|uav|all] [env=fast|paper] [coalition.n_uavs=8] [logger=csv|wandb|tensorboard] [seed=0] ...
defaults:
  - train_schema
  - algo: mappo
  - group: all
  - env: fast
  - coalition: default
  - logger: csv
  - _self_               # before the preset, so that preset=paper can change the keys below
  - preset: learn        # learn | long (before the 10-minute default) | paper: the paper's whole system (docs/paper.md)
  - optional algo_preset@algo: ${algo}_${preset}   # preset=paper: conf/algo_preset/<algo>_paper.yaml

seed: 0
total_timesteps: null   # when set, bounds the training of each stage (env frames)
threads: 1              # torch threads; 1 is fastest on 2 shared cores (docs/benchmarks.md)
device: cpu             # the learner's torch device (cuda, cuda:1, mps); the simulator stays numpy on the CPU
ugv_model: null         # group=uav: a trained UGV checkpoint to record demos with
resume: null            # a checkpoint to continue training from (its group's stage), in its run folder
demo_episodes: 512      # UGV demo episodes recorded for the UAV stage
eval_episodes: 500      # fresh episodes of the final evaluation of each stage
eval_freq: 250000        # frames between evaluations during training (best model kept)
progress_bar: true
collector:
  workers: 1
  # The worker collects the next batch while the learner trains (one batch off-policy, reproducible);
  # preset=paper (the paper's on-policy MAPPO) and preset=long collect synchronously.
  asynchronous: ${equal:${preset},learn}
mission:                # stage "mission" of group=all (see evaluate.yaml)
  episodes: 200
  methods: [meancrft, meancrft_plus, iadrl, no_zones]   # the paper's MEANCRFT, the improved one, the baselines
  controllers: [learned, scripted]   # evaluate.py adds `recovering` (the scripted controller takes over stalls)
  recovered_groups: [ugv, uav]   # the groups `recovering` hands to the scripted controller when they stall
  launch_reach: null    # metres; null: meancrft_plus takes off 12 m from its targets (MEANCRFT_LAUNCH_REACH)
  media: true

hydra:
  help:
    app_name: meancrft-train (python train.py)
    template: |-
      ${hydra.help.app_name}: the paper's two-stage training. Stage ugv trains the UGVs in UGVEnv;
      stage uav records UGV demos with that model and trains the UAVs in UAVEnv on them; stage
      mission (group=all) flies MEANCRFT and the baselines with the trained models and writes
      report.md. Everything goes to the run folder (runs/<date>/<time>/). docs/configuration.md
      explains every group and key.

        python train.py algo=maddpg group=ugv seed=1
        python train.py -m algo=maddpg,mappo seed=0,1,2     # a sweep
        python train.py preset=paper algo=maddpg            # the paper's whole system (docs/paper.md)
        python train.py resume=runs/<date>/<time>/ugv_interrupted.pt

      == Config groups (group=option) ==
      ${config_groups:experiment,algo_preset}

      == Config (override any key: foo.bar=value) ==
      $CONFIG
  run:
    dir: ${run_folder:${resume},runs/${now:%Y-%m-%d}/${now:%H-%M-%S}}  # resume= continues in its checkpoint's run folder
  sweep:
    dir: runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
