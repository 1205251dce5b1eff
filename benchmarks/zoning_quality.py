"""Zoning quality and cost: paper mean shift vs near-minimum cover vs the exact minimum.

Usage::

    python benchmarks/zoning_quality.py --out zoning_quality.md --figure docs/figures/zoning_example.png

Prints a markdown report: mean number of zones per method on seeded random
layouts (uniform and clustered, 200 m square, R = 25 m), the tour lengths of
the orderings, and wall times for 10^4 and 10^5 targets.  Single-threaded.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core: the box is shared

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from meancrft_rl.io import atomic_path, atomic_write_text  # noqa: E402
from meancrft_rl.zoning import assign_zones, order_zones, path_length  # noqa: E402

SIDE = 200.0
RADIUS = 25.0


def layout(kind: str, n: int, seed: int) -> np.ndarray:
    """A seeded layout of ``n`` targets in a SIDE x SIDE square."""
    rng = np.random.default_rng([seed, n, kind == "clustered"])
    if kind == "uniform":
        return rng.uniform(0, SIDE, (n, 2))
    centres = rng.uniform(0.15 * SIDE, 0.85 * SIDE, (int(rng.integers(2, 6)), 2))
    pts = centres[rng.integers(0, len(centres), n)] + rng.normal(0, 0.06 * SIDE, (n, 2))
    return np.clip(pts, 0, SIDE)


def quality_rows(sizes, n_layouts, big_sizes, n_big):
    rows = []
    plan = [(k, n, n_layouts) for k in ("uniform", "clustered") for n in sizes]
    plan += [(k, n, n_big) for k in ("uniform", "clustered") for n in big_sizes]
    for kind, n, count in plan:
        res = {m: [] for m in ("meanshift", "greedy", "cover", "exact")}
        t_cover = []
        for seed in range(count):
            pts = layout(kind, n, seed)
            res["meanshift"].append(assign_zones(pts, RADIUS, method="meanshift").n_zones)
            res["greedy"].append(assign_zones(pts, RADIUS, refine=False).n_zones)
            t = time.perf_counter()
            res["cover"].append(assign_zones(pts, RADIUS).n_zones)
            t_cover.append(time.perf_counter() - t)
            res["exact"].append(assign_zones(pts, RADIUS, method="exact").n_zones)
        r = {m: np.asarray(v, float) for m, v in res.items()}
        rows.append(
            dict(
                kind=kind, n=n, layouts=count,
                meanshift=r["meanshift"].mean(), greedy=r["greedy"].mean(),
                cover=r["cover"].mean(), exact=r["exact"].mean(),
                gap_ms=(r["meanshift"] / r["exact"]).mean() - 1,
                gap_greedy=(r["greedy"] / r["exact"]).mean() - 1,
                gap_cover=(r["cover"] / r["exact"]).mean() - 1,
                cover_opt=(r["cover"] == r["exact"]).mean(),
                cover_le_ms=(r["cover"] <= r["meanshift"]).mean(),
                t_cover_ms=1e3 * np.mean(t_cover),
            )
        )
        print(f"  quality {kind} N={n}: done", file=sys.stderr, flush=True)
    return rows


def tour_rows(n, count):
    """Open-path length from the square's corner, per ordering (cover zones)."""
    out = {"tour": [], "density": [], "found": []}
    start = np.zeros(2)
    for seed in range(count):
        pts = layout("uniform", n, seed)
        c = assign_zones(pts, RADIUS, order="found").centers
        for order in out:
            perm = order_zones(c, start, order, points=pts, radius=RADIUS)
            out[order].append(path_length(c[perm], start))
    return dict(n=n, layouts=count, **{k: float(np.mean(v)) for k, v in out.items()})


def timing_rows(repeats):
    rows = []
    cases = [(10_000, 2000.0), (10_000, SIDE), (100_000, 2000.0)]
    for n, side in cases:
        pts = np.random.default_rng(n).uniform(0, side, (n, 2))
        for method in ("cover", "meanshift"):
            best, zones = np.inf, 0
            for _ in range(repeats if n <= 10_000 else 1):
                t = time.perf_counter()
                z = assign_zones(pts, RADIUS, method=method)
                best = min(best, time.perf_counter() - t)
                zones = z.n_zones
            rows.append(dict(n=n, side=side, method=method, seconds=best, zones=zones))
            print(f"  timing N={n} side={side:g} {method}: {best:.3f} s", file=sys.stderr, flush=True)
    return rows


def markdown(q, tours, timings, args) -> str:
    lines = [
        f"Zoning benchmark: `python benchmarks/zoning_quality.py {' '.join(args)}`",
        "",
        f"R = {RADIUS:g} m, targets in a {SIDE:g} m square; numpy {np.__version__}, "
        f"Python {platform.python_version()}, one thread ({os.cpu_count()} CPUs on the machine).",
        "",
        "Mean number of zones (exact = minimum over the candidate set, set-cover ILP):",
        "",
        "| layout | N | layouts | meanshift (paper) | greedy only | cover (default) | exact |"
        " meanshift gap | greedy gap | cover gap | cover optimal | cover <= meanshift | cover ms/call |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in q:
        lines.append(
            f"| {r['kind']} | {r['n']} | {r['layouts']} | {r['meanshift']:.2f} | {r['greedy']:.2f} | "
            f"{r['cover']:.2f} | {r['exact']:.2f} | {100 * r['gap_ms']:+.1f}% | "
            f"{100 * r['gap_greedy']:+.1f}% | {100 * r['gap_cover']:+.1f}% | "
            f"{100 * r['cover_opt']:.0f}% | {100 * r['cover_le_ms']:.0f}% | {r['t_cover_ms']:.1f} |"
        )
    lines += [
        "",
        "Gaps are the mean of (zones / exact - 1) per layout.",
        "",
        f"Mean open-path length from the corner (0, 0) through the cover zones, uniform "
        f"N = {tours['n']} ({tours['layouts']} layouts): tour {tours['tour']:.0f} m, "
        f"density {tours['density']:.0f} m, found {tours['found']:.0f} m.",
        "",
        "Wall time (best of repeats for 10^4, one run for 10^5), uniform targets:",
        "",
        "| N | square side (m) | method | seconds | zones |",
        "|---:|---:|---|---:|---:|",
    ]
    for t in timings:
        lines.append(
            f"| {t['n']:,} | {t['side']:g} | {t['method']} | {t['seconds']:.3f} | {t['zones']} |"
        )
    return "\n".join(lines) + "\n"


def figure(path: Path) -> None:
    """Both methods' zones on one layout, side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    pts = np.concatenate([layout("clustered", 45, 3), layout("uniform", 15, 3)])
    start = np.zeros(2)
    fig, axes = plt.subplots(1, 2, figsize=(12, 6.2))
    cmap = plt.get_cmap("tab20")
    for ax, method in zip(axes, ("meanshift", "cover")):
        z = assign_zones(pts, RADIUS, method=method, start=start)
        for k, c in enumerate(z.centers):
            ax.add_patch(Circle(c, RADIUS, fill=True, alpha=0.12, color=cmap((7 * k) % 20)))
            ax.add_patch(Circle(c, RADIUS, fill=False, lw=1.2, color=cmap((7 * k) % 20)))
            ax.annotate(str(k + 1), c, ha="center", va="center", fontsize=9, weight="bold")
        ax.scatter(*pts.T, c=[cmap((7 * k) % 20) for k in z.labels], s=16, edgecolor="k", lw=0.4,
                   zorder=3)
        route = np.vstack([start, z.centers])
        ax.plot(*route.T, "k--", lw=0.8, alpha=0.6)
        ax.plot(*start, "k^", ms=9)
        ax.set_title(f"{method}: {z.n_zones} zones, tour {path_length(z.centers, start):.0f} m")
        ax.set_xlim(-RADIUS, SIDE + RADIUS)
        ax.set_ylim(-RADIUS, SIDE + RADIUS)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    fig.suptitle(f"{len(pts)} targets, R = {RADIUS:g} m; numbers = service order from the start (triangle)")
    fig.tight_layout()
    with atomic_path(path, suffix=path.suffix) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", type=Path, help="also write the markdown report here (atomically)")
    p.add_argument("--figure", type=Path, help="write the side-by-side example figure here")
    p.add_argument("--layouts", type=int, default=200, help="layouts per small N (default 200)")
    p.add_argument("--big-layouts", type=int, default=20, help="layouts for N = 100, 200")
    p.add_argument("--repeats", type=int, default=3, help="timing repeats for 10^4 targets")
    p.add_argument("--quick", action="store_true", help="a fast smoke run (few layouts)")
    p.add_argument("--docs", action="store_true", help="also write the report into docs/benchmarks.md")
    args = p.parse_args(argv)
    raw = sys.argv[1:] if argv is None else list(argv)
    if args.quick:
        args.layouts, args.big_layouts, args.repeats = 5, 2, 1
    if args.figure:
        figure(args.figure)
        print(f"figure written to {args.figure}", file=sys.stderr)
    q = quality_rows((10, 20, 50), args.layouts, (100, 200), args.big_layouts)
    tours = tour_rows(200, 50 if not args.quick else 3)
    timings = timing_rows(args.repeats)
    text = markdown(q, tours, timings, raw)
    print(text)
    if args.out:
        atomic_write_text(args.out, text)
    if args.docs:
        from benchmarks.report import update_section

        update_section("zoning", "## Zoning quality and cost\n\n" + text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
