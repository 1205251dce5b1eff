"""Evaluate trained models in the mission against the baselines (Hydra):
``python evaluate.py run=<train.py run directory> mission.episodes=1000``.

See docs/configuration.md and docs/results.md.
"""

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from meancrft_rl.cli import evaluate, schema

schema.register()


@hydra.main(version_base="1.3", config_path="conf", config_name="evaluate")
def main(cfg: DictConfig) -> None:
    evaluate.run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
