algo:
  name: maddpg
  preset: learn
  total_timesteps: 3000000
  group_total_timesteps: {}
  hyperparameters:
    actor_lr: 0.001
    critic_lr: 0.001
    gamma: 0.99
    tau: 0.01
    batch_size: 1024
    buffer_size: 1000000
    hidden:
    - 128
    - 128
    activation: relu
    max_grad_norm: null
    actor_param_penalty: 0.001
    frames_per_batch: 1024
    gradient_steps: 8
    warmup_frames: 10000
    warmup_actions: random
    noise: gaussian
    sigma_init: 0.5
    sigma_end: 0.05
    annealing_frames: 1000000
    ou_theta: 0.15
    share_actor_params: true
    actor_agent_id: false
    critic: agent_centric
    network: set
    entity_width: 32
    policy_gradient: own
    storage: memory
    memmap_dir: null
    replay_observation_dtype: float32
    imitation_coef: 0.0
    imitation_coef_end: 0.0
    imitation_frames: 1000000
  group_hyperparameters:
    uav:
      batch_size: 512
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
    - n_ugvs: 2
      n_uavs: 4
      n_targets: 4
      max_steps: 32
    - n_ugvs: 1
      n_uavs: 2
      max_steps: 32
    - n_ugvs: 2
      n_uavs: 8
      max_steps: 32
    - n_ugvs: 4
      n_uavs: 16
      max_steps: 32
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
      max_steps: 32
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
      max_steps: 32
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
      max_steps: 32
  variant_batches: 8
  variant_lead_frames:
    ugv: 0
    uav: 294912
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
  - scripted
  recovered_groups:
  - ugv
  - uav
  launch_reach: null
  battery_margin: null
  media: true
  jobs: 1
seed: 0
total_timesteps: 1000000
threads: 1
device: cpu
collector:
  workers: 1
  asynchronous: true
ugv_model: null
resume: null
demo_episodes: 512
eval_episodes: 500
eval_freq: 250000
progress_bar: true
preset: learn
