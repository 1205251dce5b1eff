"""Callbacks in Stable-Baselines3's shape.

Hooks: ``on_training_start``, ``on_batch`` (after each collected batch, before any update on
it), ``on_update`` (after each gradient update), ``on_iteration_end`` (after the updates of a
batch), ``on_training_end``. ``on_batch``, ``on_update`` and ``on_iteration_end`` returning
``False`` stop training. ``num_timesteps`` counts the frames trained on: ``on_batch`` sees the
new batch counted, and a stop there drops the batch (and takes it off the count again); a stop
in ``on_update`` or ``on_iteration_end`` keeps it. Evaluations and checkpoints run at
``on_iteration_end``, so a saved model has trained on exactly the frames it counts.

Metrics go to TorchRL loggers (``torchrl.record.loggers``: ``CSVLogger``, ``TensorboardLogger``,
``WandbLogger``, any ``Logger``) with environment frames as the step, through
:func:`log_scalars`. Console lines (``verbose``) go to the ``logging`` logger of this module, and
are printed with ``tqdm.write`` when no handler shows them; while :class:`ProgressBarCallback`'s
bar is up, console logging handlers write through ``tqdm.write`` too, so the bar stays whole.
"""

from __future__ import annotations

import csv
import io
import logging
import math
import numbers
import time
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional, Sequence, Union

from tensordict import TensorDictBase

from ..io import PathType, atomic_write_text
from .evaluation import evaluate_policy

if TYPE_CHECKING:
    from torchrl.record.loggers import Logger

log = logging.getLogger(__name__)


def scalars(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Union[int, float]]:
    """The numbers of a nested mapping (e.g. an :func:`evaluate_policy` result) under flat keys
    ``prefix + "outer/inner"``; other values (strings, ``None``, arrays) are left out."""
    flat: dict[str, Union[int, float]] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(scalars(value, f"{name}/"))
        elif isinstance(value, (bool, numbers.Integral)):
            flat[name] = int(value)
        elif isinstance(value, numbers.Real):
            flat[name] = float(value)
        elif getattr(value, "ndim", None) == 0 and hasattr(value, "item"):  # a 0-d tensor or array
            flat[name] = value.item()
    return flat


def log_scalars(loggers: Sequence["Logger"], metrics: Mapping[str, Any], step: int, prefix: str = "") -> dict:
    """Send the :func:`scalars` of ``metrics`` to every TorchRL logger with ``step`` (env frames)
    as their step: one ``log_metrics`` call per logger (one wandb history row). Returns them."""
    flat = scalars(metrics, prefix)
    if flat:
        for logger in loggers:
            logger.log_metrics(flat, step=int(step))
    return flat


def say(message: str) -> None:
    """A console line of a ``verbose`` callback: logged (to e.g. Hydra's ``train.log`` and
    console), and printed with ``tqdm.write`` (which keeps a progress bar whole) when no logging
    handler would show it."""
    log.info(message)
    if not (log.isEnabledFor(logging.INFO) and log.hasHandlers()):
        from tqdm import tqdm

        tqdm.write(message)


class BaseCallback:
    """Subclass and override the ``_on_*`` methods; counters are kept here.

    Attributes: ``model`` (the algorithm), ``n_batches``, ``n_updates``, ``num_timesteps``.
    """

    def __init__(self, verbose: int = 0):
        self.verbose = verbose
        self.model = None
        self.n_batches = 0
        self.n_updates = 0

    @property
    def num_timesteps(self) -> int:
        return self.model.num_timesteps if self.model is not None else 0

    def init_callback(self, model) -> None:
        self.model = model
        self._init_callback()

    def on_training_start(self, total_timesteps: int) -> None:
        self._on_training_start(total_timesteps)

    def on_batch(self, batch: TensorDictBase) -> bool:
        self.n_batches += 1
        return self._on_batch(batch) is not False

    def on_update(self, losses: dict[str, float]) -> bool:
        self.n_updates += 1
        return self._on_update(losses) is not False

    def on_iteration_end(self) -> bool:
        return self._on_iteration_end() is not False

    def on_training_end(self) -> None:
        self._on_training_end()

    def _init_callback(self) -> None:
        pass

    def _on_training_start(self, total_timesteps: int) -> None:
        pass

    def _on_batch(self, batch: TensorDictBase) -> Optional[bool]:
        return True

    def _on_update(self, losses: dict[str, float]) -> Optional[bool]:
        return True

    def _on_iteration_end(self) -> Optional[bool]:
        return True

    def _on_training_end(self) -> None:
        pass


class CallbackList(BaseCallback):
    """Runs several callbacks in order; training stops if any of them asks."""

    def __init__(self, callbacks: Sequence[BaseCallback]):
        super().__init__()
        self.callbacks = list(callbacks)

    def _init_callback(self) -> None:
        for c in self.callbacks:
            c.init_callback(self.model)

    def _on_training_start(self, total_timesteps: int) -> None:
        for c in self.callbacks:
            c.on_training_start(total_timesteps)

    def _on_batch(self, batch) -> bool:
        return all([c.on_batch(batch) for c in self.callbacks])

    def _on_update(self, losses) -> bool:
        return all([c.on_update(losses) for c in self.callbacks])

    def _on_iteration_end(self) -> bool:
        return all([c.on_iteration_end() for c in self.callbacks])

    def _on_training_end(self) -> None:
        for c in self.callbacks:
            c.on_training_end()


def as_callback(callback: Union[BaseCallback, Sequence[BaseCallback]]) -> BaseCallback:
    if isinstance(callback, BaseCallback):
        return callback
    if isinstance(callback, (list, tuple)) and all(isinstance(c, BaseCallback) for c in callback):
        return CallbackList(callback)
    raise TypeError(f"callback must be a BaseCallback or a list of them, got {type(callback).__name__}")


class EvalCallback(BaseCallback):
    """Every ``eval_freq`` timesteps, evaluate the model deterministically on ``eval_env`` over
    ``n_eval_episodes`` episodes; keep the best model (highest success rate, then return) at
    ``best_model_save_path/best_model.pt``.

    ``callback_after_eval`` (e.g. :class:`StopTrainingOnSuccessRate`) runs after each evaluation
    and may stop training. ``eval_at_end=True`` also evaluates the final model when training
    ends (unless it was just evaluated), so frames after the last periodic evaluation count.
    Results: ``last_result``, ``best_success_rate``, ``best_mean_reward``, ``evaluations`` (a
    list of ``(timesteps, result)``). Every evaluation goes to ``loggers`` (TorchRL loggers) as
    ``<prefix>eval/<key>`` scalars (``ugv/eval/success_rate``, ``ugv/eval/ugv/mean_reward``, ...)
    at the model's frame count, and with ``verbose`` to the console and log (:func:`say`).
    """

    def __init__(self, eval_env, n_eval_episodes: int = 100, eval_freq: int = 10_000,
                 best_model_save_path: Optional[PathType] = None, callback_after_eval: Optional[BaseCallback] = None,
                 deterministic: bool = True, eval_at_end: bool = False, verbose: int = 1,
                 loggers: Sequence["Logger"] = (), prefix: str = ""):
        super().__init__(verbose)
        self.loggers, self.prefix = list(loggers), prefix
        if eval_freq < 1 or n_eval_episodes < 1:
            raise ValueError(f"eval_freq and n_eval_episodes must be positive, got {eval_freq} and {n_eval_episodes}")
        self.eval_env, self.n_eval_episodes, self.eval_freq = eval_env, n_eval_episodes, eval_freq
        self.best_model_save_path = None if best_model_save_path is None else Path(best_model_save_path)
        self.callback_after_eval = callback_after_eval
        self.deterministic, self.eval_at_end = deterministic, eval_at_end
        self.best_success_rate, self.best_mean_reward = -math.inf, -math.inf
        self.last_result: dict[str, Any] = {}
        self.evaluations: list[tuple[int, dict[str, Any]]] = []
        self._next_eval, self._scheduled_for = eval_freq, None
        self.seconds = 0.0  # wall time of the evaluations (and best-model saves)

    def _init_callback(self) -> None:
        if self.callback_after_eval is not None:
            self.callback_after_eval.init_callback(self.model)
        if self._scheduled_for is not self.model:  # later learn() calls of the model keep the schedule
            self._next_eval, self._scheduled_for = self.model.num_timesteps + self.eval_freq, self.model

    def _on_iteration_end(self) -> bool:
        if self.num_timesteps < self._next_eval:
            return True
        self._next_eval += self.eval_freq * max(1, (self.num_timesteps - self._next_eval) // self.eval_freq + 1)
        self._evaluate()
        if self.callback_after_eval is not None:
            self.callback_after_eval.parent = self
            return self.callback_after_eval.on_iteration_end()
        return True

    def _on_training_end(self) -> None:
        just_evaluated = bool(self.evaluations) and self.evaluations[-1][0] == self.num_timesteps
        if self.eval_at_end and not just_evaluated:
            self._evaluate()

    def _evaluate(self) -> None:
        started = time.perf_counter()
        result = evaluate_policy(self.model, self.eval_env, self.n_eval_episodes, self.deterministic)
        self.last_result = result
        self.evaluations.append((self.num_timesteps, result))
        reward = result[self.model.group]["mean_reward"]
        success = result["success_rate"] if not math.isnan(result["success_rate"]) else -math.inf
        if (success, reward) > (self.best_success_rate, self.best_mean_reward):
            self.best_success_rate, self.best_mean_reward = success, reward
            if self.best_model_save_path is not None:
                self.model.save(self.best_model_save_path / "best_model.pt")
        self.seconds += time.perf_counter() - started
        log_scalars(self.loggers, result, self.num_timesteps, f"{self.prefix}eval/")
        if self.verbose:
            say(f"eval at {self.num_timesteps} frames ({self.model.group}): success {result['success_rate']:.3f}, "
                f"return {reward:.2f}")


class StopTrainingOnSuccessRate(BaseCallback):
    """Use as ``EvalCallback(callback_after_eval=...)``: stop once the evaluated success rate
    reaches ``threshold``."""

    def __init__(self, threshold: float, verbose: int = 1):
        super().__init__(verbose)
        if not 0.0 <= threshold <= 1.0:
            raise ValueError(f"threshold must be a success rate in [0, 1], got {threshold}")
        self.threshold = threshold
        self.parent: Optional[EvalCallback] = None

    def _on_iteration_end(self) -> bool:
        if self.parent is None:
            raise ValueError("StopTrainingOnSuccessRate must be used as EvalCallback(callback_after_eval=...)")
        reached = self.parent.last_result.get("success_rate", -1.0) >= self.threshold
        if reached and self.verbose:
            say(f"stopping: success rate {self.parent.last_result['success_rate']:.3f} >= {self.threshold}")
        return not reached


class CheckpointCallback(BaseCallback):
    """Save the model every ``save_freq`` timesteps to ``save_path/<name_prefix>_<timesteps>.pt``."""

    def __init__(self, save_freq: int, save_path: PathType, name_prefix: str = "model", verbose: int = 0):
        super().__init__(verbose)
        if save_freq < 1:
            raise ValueError(f"save_freq must be positive, got {save_freq}")
        self.save_freq, self.save_path, self.name_prefix = save_freq, Path(save_path), name_prefix
        self._next, self._scheduled_for = save_freq, None

    def _init_callback(self) -> None:
        if self._scheduled_for is not self.model:  # later learn() calls of the model keep the schedule
            self._next, self._scheduled_for = self.model.num_timesteps + self.save_freq, self.model

    def _on_iteration_end(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.save_freq
            path = self.model.save(self.save_path / f"{self.name_prefix}_{self.num_timesteps}.pt")
            if self.verbose:
                say(f"saved {path}")
        return True


class ProgressBarCallback(BaseCallback):
    """A tqdm bar over environment frames with frames per second. While it is up, the root
    logger's console handlers write through ``tqdm.write`` (``tqdm.contrib.logging``), so log
    lines (the evaluations', Hydra's) print above the bar instead of breaking it."""

    def _on_training_start(self, total_timesteps: int) -> None:
        from tqdm.auto import tqdm
        from tqdm.contrib.logging import logging_redirect_tqdm

        self._stack = ExitStack()
        self._bar = self._stack.enter_context(tqdm(total=total_timesteps, unit="frame", dynamic_ncols=True))
        self._stack.enter_context(logging_redirect_tqdm(tqdm_class=type(self._bar)))
        self._start = self.num_timesteps

    def _on_batch(self, batch) -> bool:
        done = self.num_timesteps - self._start
        self._bar.update(done - self._bar.n)
        stats = getattr(self.model, "last_batch_stats", {})
        if "success" in stats:
            self._bar.set_postfix(success=f"{stats['success']:.2f}", ret=f"{stats['episode_return']:.1f}")
        return True

    def _on_training_end(self) -> None:
        stack = getattr(self, "_stack", None)
        if stack is not None:
            stack.close()  # the console handlers back, then the bar closed


class LambdaCallback(BaseCallback):
    """Wrap plain functions ``on_batch(model, batch)`` / ``on_update(model, losses)``."""

    def __init__(self, on_batch: Optional[Callable] = None, on_update: Optional[Callable] = None):
        super().__init__()
        self._batch_fn, self._update_fn = on_batch, on_update

    def _on_batch(self, batch):
        return None if self._batch_fn is None else self._batch_fn(self.model, batch)

    def _on_update(self, losses):
        return None if self._update_fn is None else self._update_fn(self.model, losses)


class MetricsLogger(BaseCallback):
    """One row per iteration: frames, frames per second, the finished episodes' statistics
    (return and every scalar ``info`` entry) and the mean losses of the iteration's updates.

    Rows are kept in ``rows`` and appended to ``csv_path`` (one line per iteration, the table
    of all columns). A row with a column the file's header lacks (losses once MADDPG's warm-up
    ends, episode statistics once the first episodes finish) rewrites the file atomically with
    the header grown by it, earlier rows leaving the new cells empty; a column set only grows,
    so that happens a few times per run at most. Every row's scalars but ``frames`` also go to
    ``loggers`` (TorchRL loggers) as ``<prefix><column>`` with the frames as the step.

    With ``append=True`` the rows already in ``csv_path`` up to the model's frame count are kept
    in front of the new ones (a resumed run continues its curve; rows of frames after the
    checkpoint are dropped, since training from the checkpoint replaces them, which rewrites
    the file once). Without it, the first row replaces a file already there.
    """

    def __init__(self, csv_path: Optional[PathType] = None, loggers: Sequence["Logger"] = (), prefix: str = "",
                 append: bool = False):
        super().__init__()
        if append and csv_path is None:
            raise ValueError("append=True needs a csv_path to append to")
        self.csv_path = None if csv_path is None else Path(csv_path)
        self.loggers, self.prefix, self.append = list(loggers), prefix, append
        self.rows: list[dict[str, float]] = []
        self._columns: Optional[list[str]] = None  # the file's header; None: the next row (re)writes the file
        self._losses: dict[str, list[float]] = {}

    def _init_callback(self) -> None:
        if self.append and self.csv_path.is_file() and not self.rows:
            columns, rows = read_csv_table(self.csv_path)
            self.rows = [row for row in rows if row["frames"] <= self.num_timesteps]
            if len(self.rows) == len(rows) and _ends_with_newline(self.csv_path):
                self._columns = columns  # continue the file as it is
            else:
                self._columns = _columns(self.rows)
                write_csv(self.csv_path, self.rows, self._columns)

    def _on_update(self, losses) -> bool:
        for k, v in losses.items():
            self._losses.setdefault(k, []).append(float(v))
        return True

    def _on_iteration_end(self) -> bool:
        row = {"frames": self.num_timesteps, "updates": self.model.num_updates, "fps": round(self.model.fps, 1),
               **{k: v for k, v in self.model.last_batch_stats.items()},
               **{k: sum(v) / len(v) for k, v in self._losses.items()}}
        self._losses = {}
        self.rows.append(row)
        if self.csv_path is not None:
            self._write(row)
        log_scalars(self.loggers, {k: v for k, v in row.items() if k != "frames"}, self.num_timesteps, self.prefix)
        return True

    def _write(self, row: dict) -> None:
        if self._columns is not None and all(k in self._columns for k in row):
            append_csv(self.csv_path, row, self._columns)
        else:
            self._columns = [*(self._columns or []), *(k for k in row if k not in (self._columns or ()))]
            write_csv(self.csv_path, self.rows, self._columns)


def _columns(rows: list[dict]) -> list[str]:
    return list(dict.fromkeys(k for row in rows for k in row))


def _ends_with_newline(path: Path) -> bool:
    with open(path, "rb") as f:
        f.seek(0, 2)
        if f.tell() == 0:
            return False
        f.seek(-1, 2)
        return f.read(1) == b"\n"


def write_csv(path: Path, rows: list[dict], columns: Optional[Sequence[str]] = None) -> None:
    """Rows with possibly different keys, as one CSV (``columns``, by default the union of the
    rows' keys in order of appearance), written atomically."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns if columns is not None else _columns(rows)),
                            lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buffer.getvalue())


def append_csv(path: Path, row: dict, columns: Sequence[str]) -> None:
    """Append ``row`` as one line to a file written by :func:`write_csv` with these ``columns``."""
    with open(path, "a", newline="") as f:
        csv.DictWriter(f, fieldnames=list(columns), lineterminator="\n").writerow(row)


def read_csv(path: Path) -> list[dict]:
    """The rows of a file written by :func:`write_csv`, numbers as floats (``frames`` and
    ``updates`` as ints); empty cells are left out of their row."""
    return read_csv_table(path)[1]


def read_csv_table(path: Path) -> tuple[list[str], list[dict]]:
    """The header and the rows (as :func:`read_csv`) of a file written by :func:`write_csv`; a
    last line without its newline (a write cut short) is left out."""
    text = Path(path).read_text()
    if text and not text.endswith("\n"):
        text = text[:text.rfind("\n") + 1]
    reader = csv.DictReader(io.StringIO(text, newline=""))
    rows = [{k: float(v) for k, v in row.items() if v not in ("", None) and k is not None} for row in reader]
    for row in rows:
        for key in ("frames", "updates"):
            if key in row:
                row[key] = int(row[key])
    return list(reader.fieldnames or []), rows
