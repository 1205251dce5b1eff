defaults:
  - env_schema
  - _self_

# A small preset that trains in minutes on 2 cores (the benchmark configurations of docs/benchmarks.md).
ugv:
  num_envs: 1024           # 1.55x the training frames/s of 256 envs (benchmarks/collector_scaling.py)
  n_ugvs: 2
  n_targets: 2
  n_obstacles: 3
  n_terrain: 1
  zone_radius: 25.0
  max_steps: 100
  reward:
    collision_penalty: 20.0  # learned UGVs avoid collisions better with it (docs/benchmarks.md)
uav:
  num_envs: 1024
  n_ugvs: 2
  n_uavs: 4
  n_targets: 4
  n_obstacles: 2
  n_terrain: 0
  zone_radius: 25.0
  max_steps: 100
  target_reach: null  # each UAV's first target within the battery's round trip (.inf: anywhere)
  reward:             # RewardConfig fields; the rest keep their defaults (docs/environments.md)
    collision_penalty: 20.0  # far fewer UAV collisions than with 5 (docs/benchmarks.md)
eval_num_envs: 500

# The mission world (MissionEnv): clusters of targets in a 300 m square, vehicles at the centre.
mission:
  world_size: 300.0
  n_targets: 10
  aerial_fraction: 0.5
  n_clusters: [2, 3]
  cluster_radius: 30.0
  obstacles_per_cluster: [1, 6]
  terrain_per_cluster: [0, 2]
  depot_radius: 10.0
  max_steps: 1500
