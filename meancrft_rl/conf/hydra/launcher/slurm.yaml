# A Slurm cluster through submitit (pip install "meancrft_rl[cluster]"): one job per sweep point.
#   python train.py -m seed=0,1,2 hydra/launcher=slurm hydra.launcher.partition=<yours>
# SIGTERM before the time limit saves <group>_interrupted.pt; resume= continues it exactly.
defaults:
  - submitit_slurm

timeout_min: 120
cpus_per_task: 2
mem_gb: 8
signal_delay_s: 120
array_parallelism: 64
