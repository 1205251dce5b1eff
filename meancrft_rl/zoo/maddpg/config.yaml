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
    share_actor_params: false
    actor_agent_id: true
    critic: agent_centric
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
    n_targets: 2
    n_obstacles: 3
    n_terrain: 1
    zone_radius: 25.0
    max_steps: 100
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
    n_targets: 4
    n_obstacles: 2
    n_terrain: 0
    zone_radius: 25.0
    max_steps: 100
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
    n_uavs: 4
    target_reach: null
  eval_num_envs: 500
  mission:
    world_size: 300.0
    n_targets: 10
    aerial_fraction: 0.5
    n_clusters:
    - 2
    - 3
    cluster_radius: 30.0
    obstacles_per_cluster:
    - 1
    - 6
    terrain_per_cluster:
    - 0
    - 2
    depot_radius: 10.0
    target_placement: clustered
    max_steps: 1500
    stall_limit: 1000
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
seed: 0
total_timesteps: null
threads: 1
device: cpu
ugv_model: null
resume: null
demo_episodes: 512
eval_episodes: 500
eval_freq: 250000
progress_bar: true
preset: learn
