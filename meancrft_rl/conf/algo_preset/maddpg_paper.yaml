# preset=paper with algo=maddpg (package algo, on top of conf/algo/maddpg.yaml): exactly
# MADDPGConfig.paper() for every stage (tests/test_config.py checks it), the paper's Table
# "Training parameters" and Algorithm 3. The frame budgets stay those of conf/algo/maddpg.yaml
# (the paper gives none), so that a preset=paper run and the default run compare at equal frames.
preset: paper
hyperparameters:
  actor_lr: 0.01           # alpha
  critic_lr: 0.01          # beta
  gamma: 0.99
  tau: 0.01
  batch_size: 1024
  buffer_size: 1000000
  hidden: [64, 64]
  critic: per_agent        # "two networks for each agent: an actor and a critic"
  actor_param_penalty: 0.001  # not in the paper: the reference MADDPG code's; without it the actor saturates (docs/paper.md)
  replay_observation_dtype: float16  # storage, not learning: the 10^6-transition buffer of 8 UAVs in under 3 GB (docs/benchmarks.md)
group_hyperparameters:     # the learn settings' per-stage changes, undone: the paper uses the same values for both
  uav:
    batch_size: 1024
