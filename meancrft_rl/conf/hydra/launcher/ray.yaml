# A Ray cluster (pip install "meancrft_rl[cluster]"): jobs as Ray tasks, on a local Ray by default
# or on the cluster of `ray.init.address` (e.g. hydra.launcher.ray.init.address=auto).
#   python evaluate.py +experiment=targets run=<run> hydra/launcher=ray
defaults:
  - ray

ray:
  remote:
    num_cpus: 2
