"""95% confidence intervals for the figures, one per kind of measurement: a rate over
episodes (Wilson), a count of events over episodes (exact Poisson), the mean of independent
runs (Student t) or of samples with a known spread (normal)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy import stats

LEVEL = 0.95
_Z = float(stats.norm.ppf(0.5 + LEVEL / 2))


def wilson(rate: float, n: int) -> tuple[float, float]:
    """Wilson score interval of a rate seen over ``n`` trials; unlike the normal one it stays
    inside [0, 1] and keeps a width at rates of 0 or 1."""
    if n <= 0:
        raise ValueError(f"n must be positive, got {n}")
    if not 0.0 <= rate <= 1.0:  # also NaN; a count passed for the rate would fail inside sqrt
        raise ValueError(f"rate must be a share in [0, 1], got {rate}")
    z2 = _Z * _Z / n
    centre = (rate + z2 / 2) / (1 + z2)
    half = _Z * math.sqrt(rate * (1 - rate) / n + z2 / (4 * n)) / (1 + z2)
    # min/max with the rate: at 0 or 1 the bound is the rate itself, which rounding can miss.
    return max(min(centre - half, rate), 0.0), min(max(centre + half, rate), 1.0)


def poisson(count: int, exposure: float = 1.0) -> tuple[float, float]:
    """Exact (Garwood) interval of an event count, divided by ``exposure`` (e.g. thousands of episodes)."""
    lo = stats.chi2.ppf((1 - LEVEL) / 2, 2 * count) / 2 if count > 0 else 0.0
    hi = stats.chi2.ppf(0.5 + LEVEL / 2, 2 * count + 2) / 2
    return float(lo) / exposure, float(hi) / exposure


def t_interval(values: Sequence[float]) -> tuple[float, float]:
    """Student-t interval of the mean of independent runs (at least two, e.g. one per seed)."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) < 2:
        raise ValueError(f"a t-interval needs at least 2 runs, got {len(v)}")
    return t_mean(float(v.mean()), float(v.std(ddof=1)), len(v))


def t_mean(mean: float, std: float, n: int) -> tuple[float, float]:
    """Student-t interval of a mean of ``n`` (at least two) samples of sample standard deviation ``std``."""
    if n < 2:
        raise ValueError(f"a t-interval needs at least 2 samples, got {n}")
    half = float(stats.t.ppf(0.5 + LEVEL / 2, n - 1)) * std / math.sqrt(n)
    return mean - half, mean + half


def normal(mean: float, std: float, n: int) -> tuple[float, float]:
    """Normal-approximation interval of a mean of ``n`` samples of standard deviation ``std``."""
    half = _Z * std / math.sqrt(n)
    return mean - half, mean + half
