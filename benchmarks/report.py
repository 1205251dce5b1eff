"""Shared helpers of the benchmarks: timing, the machine line, 95% confidence intervals, and
writing a markdown table into its own section of ``docs/benchmarks.md``.

Each benchmark owns the text between ``<!-- NAME:start -->`` and ``<!-- NAME:end -->``; the
rest of the file is left as it is. Writes are atomic.
"""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from meancrft_rl.io import atomic_write_text  # noqa: E402
from meancrft_rl.viz.intervals import t_interval, wilson  # noqa: E402

BENCHMARKS_MD = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"


def machine() -> str:
    import os

    import numpy
    import torch

    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPU cores, Python {platform.python_version()}, "
            f"numpy {numpy.__version__}, torch {torch.__version__} ({torch.get_num_threads()} thread, "
            f"THP_MEM_ALLOC_ENABLE={os.environ.get('THP_MEM_ALLOC_ENABLE', 'unset')}, kernel huge pages {_kernel_huge_pages()}), "
            f"1-min load average {os.getloadavg()[0]:.1f} at the end (above 1, other jobs shared the cores)")


def _kernel_huge_pages() -> str:
    """The kernel's transparent huge page mode (the bracketed word of its setting), or "unknown"."""
    try:
        setting = Path("/sys/kernel/mm/transparent_hugepage/enabled").read_text()
    except OSError:
        return "unknown"
    return setting.split("[", 1)[1].split("]", 1)[0] if "[" in setting else "unknown"


def ms_per_call(fn, calls: int) -> float:
    """Milliseconds per call of ``fn`` over ``calls`` timed calls, after one untimed warm-up call."""
    fn()
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - start) / calls * 1e3


def best_of_interleaved(measures: dict, repeats: int, key=max) -> dict:
    """The best of ``repeats`` calls of each of ``measures`` (name -> callable; ``key=max`` for rates,
    ``min`` for times), as ``timeit`` reports its best: on a shared machine a slower run measures
    the neighbours. The calls go in rounds that call every measure once, so a slow spell of the
    machine hits all of them, not all the runs of one."""
    runs = {name: [] for name in measures}
    for _ in range(repeats):
        for name, measure in measures.items():
            runs[name].append(measure())
    return {name: key(values) for name, values in runs.items()}


def rate_with_ci(rate: float, n: int) -> str:
    """``0.981 [0.971, 0.988]``: a share of ``n`` episodes with its 95% Wilson interval."""
    lo, hi = wilson(rate, n)
    return f"{rate:.3f} [{lo:.3f}, {hi:.3f}]"


def mean_with_ci(values, digits: int = 3, bounds: tuple[float, float] | None = (0.0, 1.0)) -> str:
    """``0.965 [0.922, 1.000]``: the mean of per-seed values with its 95% Student-t interval over
    the seeds (clipped to ``bounds``; a single value has no interval)."""
    x = [float(v) for v in values]
    mean = sum(x) / len(x)
    if len(x) < 2:
        return f"{mean:.{digits}f}"
    lo, hi = t_interval(x)
    if bounds is not None:
        lo, hi = max(bounds[0], lo), min(bounds[1], hi)
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def update_section(name: str, body: str, path: Path = BENCHMARKS_MD) -> None:
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    block = f"{start}\n{body.strip()}\n{end}"
    if start in text and end in text:
        before, rest = text.split(start, 1)
        _, after = rest.split(end, 1)
        text = before + block + after
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    atomic_write_text(path, text)
