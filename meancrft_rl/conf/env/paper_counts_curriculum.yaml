defaults:
  - paper_counts
  - _self_

# env=paper_counts with the UAV curriculum that MADDPG's UAVs need (docs/benchmarks.md, "One network
# for every count (UAVs, MADDPG ...)"): the stage's first 294,912 frames (288 batches of 1024) in
# 2 UGVs + 4 UAVs + 4 aerial targets alone (env.variant_lead_frames.uav, the first variant), then
# that count and the six cells of env=paper_counts in turn, every training episode cut at 32 steps
# (the evaluations keep env.uav's 150). The shipped maddpg_paper_scale came from
#   python train.py env=paper_counts_curriculum algo=maddpg algo.hyperparameters.network=set \
#     algo.hyperparameters.share_actor_params=true algo.hyperparameters.actor_agent_id=false total_timesteps=1000000
variant_lead_frames:
  uav: 294912
variants:
  uav:
    - {n_ugvs: 2, n_uavs: 4, n_targets: 4, max_steps: 32}
    - {n_ugvs: 1, n_uavs: 2, max_steps: 32}
    - {n_ugvs: 2, n_uavs: 8, max_steps: 32}
    - {n_ugvs: 4, n_uavs: 16, max_steps: 32}
    - {n_ugvs: 1, n_uavs: 2, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3], n_targets: [2, 6], max_steps: 32}
    - {n_ugvs: 2, n_uavs: 8, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3], n_targets: [2, 6], max_steps: 32}
    - {n_ugvs: 4, n_uavs: 16, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3], n_targets: [2, 6], max_steps: 32}
