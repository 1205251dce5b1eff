"""The loggers of a run folder, TorchRL's (``torchrl.record.loggers``): ``CSVLogger`` (always, unless
``logger.csv=false``), ``TensorboardLogger`` (``logger=tensorboard`` or ``logger.tensorboard=true``)
and ``WandbLogger`` (``logger=wandb``: offline by default; ``logger.mode=online|offline|disabled``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Optional

from omegaconf import DictConfig, OmegaConf

from ..algos.callbacks import log_scalars


class RunLoggers:
    """The TorchRL loggers of one ``train.py`` or ``evaluate.py`` run folder ``out``.

    ``stage(name)`` gives the loggers a stage logs to: the run's ``CSVLogger``
    (``<out>/csv/scalars/<name>.csv``, one ``step,value`` line per logged value) and
    ``TensorboardLogger`` (event files in ``<out>/tensorboard``), which the stages share and which
    got the flattened resolved config as hyperparameters, and a wandb run of the stage's own:
    ``job_type`` the stage, ``group`` the sweep folder in a Hydra multirun, the resolved config as
    its config, files in ``<out>/wandb``. Starting a stage finishes the previous stage's wandb run;
    :meth:`close` (or ``finish``) finishes everything.
    """

    def __init__(self, cfg: DictConfig, out: Path):
        self.cfg, self.out = cfg, Path(out)
        self.shared: list = []
        self.wandb = None
        logger_cfg = cfg.logger
        if logger_cfg.get("csv", True):
            from torchrl.record.loggers import CSVLogger

            self.shared.append(CSVLogger("csv", log_dir=str(self.out)))
        if logger_cfg.get("tensorboard", False):
            import importlib.util

            from torchrl.record.loggers import TensorboardLogger

            if importlib.util.find_spec("tensorboard") is None:
                raise ImportError("logger=tensorboard (logger.tensorboard=true) needs the tensorboard package: "
                                  "pip install -e '.[tensorboard]'")

            self.shared.append(TensorboardLogger("tensorboard", log_dir=str(self.out)))
        hyperparameters = flat_config(cfg)
        for logger in self.shared:
            logger.log_hparams(hyperparameters)

    @property
    def wandb_enabled(self) -> bool:
        return bool(self.cfg.logger.wandb) and self.cfg.logger.mode != "disabled"

    def stage(self, name: str) -> list:
        """The loggers of stage ``name`` (``ugv``, ``uav``, ``mission``), starting its wandb run."""
        self._finish_wandb()
        if self.wandb_enabled:
            self.wandb = _wandb_logger(self.cfg, self.out, name)
        return [*self.shared, *([self.wandb] if self.wandb is not None else [])]

    @staticmethod
    def sink(loggers) -> Callable[[dict, int], None]:
        """``sink(row, step)``, as ``evaluate_mission`` calls its sinks: the row to every logger."""
        return lambda row, step: log_scalars(loggers, row, step)

    def close(self) -> None:
        self._finish_wandb()
        for logger in self.shared:
            logger.shutdown()  # TensorBoard: flush and close the writer
            for f in getattr(logger.experiment, "files", {}).values():  # the CSV logger's open files
                f.close()
        self.shared = []

    finish = close

    def _finish_wandb(self) -> None:
        if self.wandb is not None:
            self.wandb.shutdown()  # wandb's run.finish()
            self.wandb = None


def _wandb_logger(cfg: DictConfig, out: Path, stage: str):
    import wandb
    from torchrl.record.loggers import WandbLogger

    # ``offline=False``: TorchRL's offline flag sets WANDB_MODE for the whole process; wandb's own
    # ``mode`` says the same for this run only.
    return WandbLogger(f"{stage}-{out.name}", offline=False, save_dir=str(out), project=cfg.logger.project,
                       log_env_packages=False, mode=cfg.logger.mode, group=sweep_group(), job_type=stage,
                       config=OmegaConf.to_container(cfg, resolve=True), reinit=_reinit(wandb.__version__))


def _reinit(version: str):
    """Finish a run still active in the process (another script's) before starting one."""
    numbers = tuple(int(part) for part in version.split(".")[:3] if part.isdigit())
    return "finish_previous" if numbers >= (0, 19, 10) else True  # a boolean is deprecated since then


def sweep_group() -> Optional[str]:
    """The wandb group of a Hydra multirun's jobs: the sweep folder (its last two parts,
    ``<date>/<time>`` for the default ``runs/multirun/<date>/<time>``); ``None`` outside one."""
    from hydra.core.hydra_config import HydraConfig

    try:
        hydra_cfg = HydraConfig.get()
    except ValueError:  # not run by Hydra (a test, a script calling train.run)
        return None
    if hydra_cfg.mode is None or hydra_cfg.mode.name != "MULTIRUN":
        return None
    return "/".join(Path(hydra_cfg.sweep.dir).parts[-2:])


def flat_config(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config as ``{"algo.hyperparameters.lr": 0.0003, ...}`` with values TensorBoard's
    hyperparameters take (numbers, strings, booleans; lists and nulls as their text)."""
    def flatten(node, prefix: str):
        for key, value in node.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict):
                yield from flatten(value, f"{name}.")
            elif isinstance(value, (bool, int, float, str)):
                yield name, value
            else:
                yield name, str(value)

    return dict(flatten(OmegaConf.to_container(cfg, resolve=True), ""))


def start_wandb(cfg: DictConfig, out: Path, stage: str = "mission"):
    """``evaluate.py``'s loggers: ``([sink], loggers)``, the sink sending a row to every logger of
    :class:`RunLoggers` ``.stage(stage)``; call ``loggers.finish()`` when done."""
    loggers = RunLoggers(cfg, out)
    return [loggers.sink(loggers.stage(stage))], loggers
