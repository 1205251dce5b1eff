defaults:
  - paper
  - _self_

# env=paper, trained across the paper's vehicle counts and zone radii: each stage trains in turn in
# every variant below (env.variants, learn_across, 8 batches each) and evaluates in env=paper's
# own counts. Other counts need the count-invariant networks:
#   python train.py env=paper_counts algo.hyperparameters.network=set
#   python train.py env=paper_counts algo=maddpg algo.hyperparameters.network=set \
#     algo.hyperparameters.share_actor_params=true algo.hyperparameters.actor_agent_id=false
# A 10 m zone lies in a 20 m arena (arena_radius) and holds 1-3 obstacles (docs/environments.md);
# its UAV variants draw 2-6 aerial targets, the most the zone holds beside the UGVs' take-off pads.
variants:
  ugv:
    - {n_ugvs: 1}
    - {n_ugvs: 2}
    - {n_ugvs: 4}
    - {n_ugvs: 1, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3]}
    - {n_ugvs: 2, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3]}
    - {n_ugvs: 4, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3]}
  uav:
    - {n_ugvs: 1, n_uavs: 2}
    - {n_ugvs: 2, n_uavs: 8}
    - {n_ugvs: 4, n_uavs: 16}
    - {n_ugvs: 1, n_uavs: 2, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3], n_targets: [2, 6]}
    - {n_ugvs: 2, n_uavs: 8, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3], n_targets: [2, 6]}
    - {n_ugvs: 4, n_uavs: 16, zone_radius: 10.0, arena_radius: 20.0, n_obstacles: [1, 3], n_targets: [2, 6]}
