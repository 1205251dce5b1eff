# preset=long with algo=mappo (package algo, on top of conf/algo/mappo.yaml): the MAPPO settings
# before the 10-minute default run (conf/preset/long.yaml).
preset: long
total_timesteps: 3000000
group_total_timesteps:
  uav: 6000000
hyperparameters:
  frames_per_batch: 8192   # 256 envs x 32 steps
group_hyperparameters:
  uav:
    lr_end: null           # a constant learning rate
    lr_frames: 3000000
