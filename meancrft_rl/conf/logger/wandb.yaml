defaults:
  - logger_schema
  - _self_

# CSV plus wandb, offline by default (sync later with `wandb sync runs/.../wandb/offline-run-*`); logger.mode=online|disabled.
# One wandb run per stage (job_type: ugv, uav, mission); the jobs of a multirun share a group (the sweep folder).
wandb: true
mode: offline
project: meancrft_rl
