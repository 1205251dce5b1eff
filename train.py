"""Train UGVs, then UAVs on recorded UGV demos (Hydra): ``python train.py algo=mappo group=uav``.

See docs/configuration.md for every config group and override.
"""

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from meancrft_rl.cli import schema, train

schema.register()


@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg: DictConfig) -> None:
    try:
        train.run(cfg, Path(HydraConfig.get().runtime.output_dir))
    except KeyboardInterrupt:
        sys.exit(130)  # the checkpoint is saved and the resume= override logged


if __name__ == "__main__":
    main()
