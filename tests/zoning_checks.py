"""Checks shared by the zoning tests (tests/test_zoning.py, tests/test_zone_order.py)."""

from __future__ import annotations

import numpy as np
from hypothesis import settings

from meancrft_rl.zoning import Zoning

RTOL = 1e-9  # the contract: every target within R (1 + 1e-9) of its zone's centre
FAST = settings(deadline=None, max_examples=30, derandomize=True)


def check_valid(z: Zoning, points, radius) -> None:
    """The guarantees every zoning must meet."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    assert z.centers.shape == (z.n_zones, 2) and len(z) == z.n_zones
    assert z.labels.shape == (n,)
    assert np.isfinite(z.centers).all()
    assert z.radius == radius
    if n == 0:
        assert z.n_zones == 0
        return
    assert z.labels.min() >= 0 and z.labels.max() < z.n_zones
    d = np.hypot(*(pts - z.centers[z.labels]).T)
    assert d.max() <= radius * (1 + RTOL), d.max() / radius
    assert (z.counts >= 1).all(), "empty zone"
    assert z.counts.sum() == n


def same(a: Zoning, b: Zoning) -> bool:
    return np.array_equal(a.centers, b.centers) and np.array_equal(a.labels, b.labels)



def seeded_layouts(n_layouts, n_range, side):
    for seed in range(n_layouts):
        rng = np.random.default_rng(1000 + seed)
        n = int(rng.integers(*n_range))
        if seed % 3 == 2:  # clustered
            c = rng.uniform(0, side, (int(rng.integers(2, 5)), 2))
            yield c[rng.integers(0, len(c), n)] + rng.normal(0, side / 12, (n, 2))
        else:
            yield rng.uniform(0, side, (n, 2))

