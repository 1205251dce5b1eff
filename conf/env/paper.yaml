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
uav:
  num_envs: 256
  n_ugvs: 2
  n_uavs: 8
  n_targets: [2, 10]
  n_obstacles: [1, 6]
  n_terrain: 0
  zone_radius: 25.0
  max_steps: 150
eval_num_envs: 500
