algo:
  name: mappo
  preset: learn
  total_timesteps: 3000000
  group_total_timesteps:
    uav: 1179648
  hyperparameters:
    lr: 0.001
    lr_end: null
    lr_frames: 3000000
    gamma: 0.99
    gae_lambda: 0.95
    clip_epsilon: 0.2
    epochs: 4
    frames_per_batch: 8192
    minibatch_size: 2048
    max_grad_norm: 10.0
    entropy_coeff: 0.01
    critic_coeff: 1.0
    loss_critic_type: l2
    clip_value: false
    normalize_advantage: true
    value_norm: popart
    hidden:
    - 64
    - 64
    activation: tanh
    policy_final_gain: 0.01
    share_params: true
    critic: shared
    network: set
    entity_width: 32
    recurrent: false
    sequence_length: 16
    imitation_coef: 0.0
    imitation_coef_end: 0.0
    imitation_frames: 2000000
  group_hyperparameters:
    uav:
      critic: per_agent
group:
  stages:
  - ugv
  - uav
  - mission
env:
  ugv:
    _target_: meancrft_rl.envs.UGVEnv
    num_envs: 256
    n_ugvs: 2
    n_targets:
    - 1
    - 6
    n_obstacles:
    - 1
    - 6
    n_terrain:
    - 0
    - 2
    zone_radius: 25.0
    arena_radius: null
    max_steps: 150
    reward:
      _target_: meancrft_rl.world.config.RewardConfig
      distance_coef: 0.05
      vehicle_danger_coef: 1.0
      vehicle_danger_width: 2.0
      obstacle_danger_coef: 1.0
      obstacle_danger_width: 2.0
      collision_penalty: 20.0
      unreached_penalty: 0.1
      lost_penalty: 20.0
      progress_coef: 1.0
      progress_around_obstacles: false
      uav_target_term: assigned
  uav:
    _target_: meancrft_rl.envs.UAVEnv
    num_envs: 256
    n_ugvs: 2
    n_targets:
    - 2
    - 10
    n_obstacles:
    - 1
    - 6
    n_terrain: 0
    zone_radius: 25.0
    arena_radius: null
    max_steps: 150
    reward:
      _target_: meancrft_rl.world.config.RewardConfig
      distance_coef: 0.05
      vehicle_danger_coef: 1.0
      vehicle_danger_width: 2.0
      obstacle_danger_coef: 1.0
      obstacle_danger_width: 2.0
      collision_penalty: 20.0
      unreached_penalty: 0.1
      lost_penalty: 20.0
      progress_coef: 1.0
      progress_around_obstacles: false
      uav_target_term: assigned
    n_uavs: 8
    target_reach: null
  eval_num_envs: 500
  mission:
    world_size: 2000.0
    n_targets: 10
    aerial_fraction: 0.5
    n_clusters:
    - 2
    - 4
    cluster_radius: 40.0
    obstacles_per_cluster:
    - 1
    - 6
    terrain_per_cluster:
    - 0
    - 2
    depot_radius: 10.0
    target_placement: clustered
    max_steps: 6000
    stall_limit: 1000
  variants:
    ugv:
    - n_ugvs: 1
    - n_ugvs: 2
    - n_ugvs: 4
    - n_ugvs: 1
      zone_radius: 10.0
      arena_radius: 20.0
      n_obstacles:
      - 1
      - 3
    - n_ugvs: 2
      zone_radius: 10.0
      arena_radius: 20.0
      n_obstacles:
      - 1
      - 3
    - n_ugvs: 4
      zone_radius: 10.0
      arena_radius: 20.0
      n_obstacles:
      - 1
      - 3
    uav:
    - n_ugvs: 1
      n_uavs: 2
    - n_ugvs: 2
      n_uavs: 8
    - n_ugvs: 4
      n_uavs: 16
    - n_ugvs: 1
      n_uavs: 2
      zone_radius: 10.0
      arena_radius: 20.0
      n_obstacles:
      - 1
      - 3
      n_targets:
      - 2
      - 6
    - n_ugvs: 2
      n_uavs: 8
      zone_radius: 10.0
      arena_radius: 20.0
      n_obstacles:
      - 1
      - 3
      n_targets:
      - 2
      - 6
    - n_ugvs: 4
      n_uavs: 16
      zone_radius: 10.0
      arena_radius: 20.0
      n_obstacles:
      - 1
      - 3
      n_targets:
      - 2
      - 6
  variant_batches: 8
coalition:
  n_ugvs: 2
  n_uavs: 8
  zone_radius: 25.0
  coalitions_per_zone: null
logger:
  wandb: false
  mode: disabled
  project: meancrft_rl
  csv: true
  tensorboard: false
mission:
  episodes: 200
  methods:
  - meancrft
  - meancrft_plus
  - iadrl
  - no_zones
  controllers:
  - learned
  - recovering
  - scripted
  recovered_groups:
  - ugv
  - uav
  launch_reach: null
  battery_margin: null
  media: true
  jobs: 1
seed: 0
total_timesteps: null
threads: 1
device: cpu
collector:
  workers: 1
ugv_model: null
resume: runs/paper_counts_set_s0/uav_interrupted.pt
demo_episodes: 512
eval_episodes: 500
eval_freq: 250000
progress_bar: false
preset: learn
