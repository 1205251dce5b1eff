defaults:
  - logger_schema
  - _self_

# CSV only: runs/<date>/<time>/metrics_<group>.csv (always written, one row per iteration) and TorchRL's
# CSVLogger, one file per scalar (training, evaluations, final results), in runs/<date>/<time>/csv/scalars/.
wandb: false
mode: disabled
project: meancrft_rl
