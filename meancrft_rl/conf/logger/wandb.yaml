defaults:
  - logger_schema
  - _self_

# CSV plus wandb, offline by default (sync later with `wandb sync runs/.../wandb`); logger.mode=online|disabled.
wandb: true
mode: offline
project: meancrft_rl
