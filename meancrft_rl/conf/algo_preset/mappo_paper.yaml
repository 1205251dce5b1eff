# preset=paper with algo=mappo (package algo, on top of conf/algo/mappo.yaml): exactly
# MAPPOConfig.paper() for every stage (tests/test_config.py checks it), the paper's Table
# "Training parameters" and Algorithm 4's GRU policy and critic. The frame budgets stay those of
# conf/algo/mappo.yaml (the paper gives none), so that a preset=paper run and the default run
# compare at equal frames.
preset: paper
hyperparameters:
  lr: 0.0007
  gamma: 0.99
  gae_lambda: 0.95
  epochs: 10
  max_grad_norm: 10.0
  activation: tanh
  policy_final_gain: 0.01  # the table's "gain"
  hidden: [64, 64, 64]     # two fully connected layers of 64, then the GRU of 64 (recurrent: hidden[-1] is the GRU)
  recurrent: true          # Algorithm 4: one GRU layer in the policy and in the critic
  sequence_length: 10      # the recurrent data chunk length
  frames_per_batch: 7680   # 256 envs x 30 steps: the paper's 25-step rollouts, rounded up to whole 10-step chunks
  minibatch_size: 7680     # the paper's single minibatch: the whole batch
group_hyperparameters:     # the learn settings' per-stage changes, undone: the paper uses the same values for both
  uav:
    critic: shared
    lr_end: null           # a constant learning rate
    lr_frames: 3000000
