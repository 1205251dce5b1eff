defaults:
  - env_schema
  - _self_

# A small preset that trains in minutes on 2 cores (the benchmark configurations of docs/benchmarks.md).
ugv:
  num_envs: 256
  n_ugvs: 2
  n_targets: 2
  n_obstacles: 3
  n_terrain: 1
  zone_radius: 25.0
  max_steps: 100
uav:
  num_envs: 256
  n_ugvs: 2
  n_uavs: 4
  n_targets: 4
  n_obstacles: 2
  n_terrain: 0
  zone_radius: 25.0
  max_steps: 100
eval_num_envs: 500
