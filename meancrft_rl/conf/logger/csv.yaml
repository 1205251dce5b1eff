defaults:
  - logger_schema
  - _self_

# CSV only (always written): runs/<date>/<time>/metrics_<group>.csv
wandb: false
mode: disabled
project: meancrft_rl
