defaults:
  - env_schema
  - _self_

# The paper's training ranges (Table "Parameters used in simulation environment"): 1-6 obstacles per
# zone, zone radius 25 m, speed 1 m/s, flight range 50 m; per-zone target counts drawn per episode.
ugv:
  num_envs: 256
  n_ugvs: 2
  n_targets: [1, 6]
  n_obstacles: [1, 6]
  n_terrain: [0, 2]
  zone_radius: 25.0
  max_steps: 150
  reward:
    collision_penalty: 20.0  # learned UGVs avoid collisions better with it (docs/benchmarks.md)
uav:
  num_envs: 256
  n_ugvs: 2
  n_uavs: 8
  n_targets: [2, 10]
  n_obstacles: [1, 6]
  n_terrain: 0
  zone_radius: 25.0
  max_steps: 150
  target_reach: null  # each UAV's first target within the battery's round trip (.inf: anywhere)
  reward:             # RewardConfig fields; the rest keep their defaults (docs/environments.md)
    collision_penalty: 20.0  # far fewer UAV collisions than with 5 (docs/benchmarks.md)
eval_num_envs: 500

# The paper's combined environment: a 2000 m square, targets in 2-4 clusters, 1-6 obstacles per
# cluster, vehicles starting at the centre; preset=paper places them uniformly (docs/paper.md).
mission:
  world_size: 2000.0
  n_targets: 10
  aerial_fraction: 0.5
  n_clusters: [2, 4]
  cluster_radius: 40.0
  obstacles_per_cluster: [1, 6]
  terrain_per_cluster: [0, 2]
  depot_radius: 10.0
  max_steps: 6000
