defaults:
  - logger_schema
  - _self_

# CSV plus TensorBoard event files in the run folder: runs/<date>/<time>/tensorboard (`tensorboard --logdir runs`).
# Needs the `tensorboard` extra (pip install -e ".[tensorboard]"). With wandb too: logger=wandb logger.tensorboard=true.
wandb: false
mode: disabled
project: meancrft_rl
tensorboard: true
