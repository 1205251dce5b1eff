# @package _global_
# The project's settings before the 10-minute default run: synchronous collection at 256 envs
# (env=fast), MAPPO's stages 3M + 6M frames at 8192 frames per batch and a constant learning rate
# (conf/algo_preset/mappo_long.yaml), and the mission stage's `recovering` rows. The shipped
# `mappo` and `maddpg` models and the docs' earlier learned runs were made with them:
#   python train.py preset=long            # 26 minutes on 2 cores (docs/benchmarks.md)
env:
  ugv:
    num_envs: 256
  uav:
    num_envs: 256
mission:
  controllers: [learned, recovering, scripted]
preset: long
