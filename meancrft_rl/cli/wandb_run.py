"""The wandb side of the loggers (offline by default; ``logger.mode=disabled`` turns it off)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf


def start_wandb(cfg: DictConfig, out: Path):
    """The metric sinks that log to a wandb run for ``cfg.logger``, and the run (``[], None`` when disabled).

    The resolved config is the run's config; the jobs of one Hydra multirun share a wandb group
    (the sweep folder's name)."""
    if not cfg.logger.wandb or cfg.logger.mode == "disabled":
        return [], None
    import wandb

    from hydra.core.hydra_config import HydraConfig

    group = None
    try:
        hydra_cfg = HydraConfig.get()
        if hydra_cfg.mode.name == "MULTIRUN":
            group = Path(hydra_cfg.sweep.dir).name
    except ValueError:
        pass
    run = wandb.init(project=cfg.logger.project, mode=cfg.logger.mode, dir=str(out), group=group,
                     config=OmegaConf.to_container(cfg, resolve=True), reinit=True)
    return [lambda row, step: run.log(row, step=step)], run
