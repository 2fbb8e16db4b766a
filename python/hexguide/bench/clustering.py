"""`hexguide bench clustering`: the paper's Table I on this machine.

The 15 m x 15 m clustering scene (walls, box piles, poles, bins, pedestrians, small clutter) is
rasterised at 150^2 ... 900^2 cells with `World.occupancy`, then made sensor-like: obstacle
edges gain and lose cells (mixed pixels), isolated false returns are sprinkled over the window
and small clumps of clutter appear. Each grid is clustered, in one run and on one thread, by

* scikit-learn's Euclidean DBSCAN on the occupied cells' centres with eps = k * res (the
  paper's "traditional DBSCAN"),
* the `dbscan` package (Wang et al.'s exact grid-accelerated DBSCAN) on the same centres,
* hexguide's grid DBSCAN on the grid (a reused `GridDbscan` writing into a kept buffer),
* `scipy.ndimage.label` with 8-connectivity on the grid, the floor for any grid labelling.

Reported per grid: median and standard deviation of the wall time, the Davies-Bouldin index
(DBI, eq. 27) and silhouette (SIL, eq. 28) of each method's clusters on the cell centres (noise
left out; SIL on a fixed random sample of cells above `--silhouette-sample`), and the speed
ratios. Point-based methods get the centres precomputed, outside the timing.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from ._timing import add_output_arguments, emit, markdown_table, measure

NAME = "clustering"
HELP = "grid DBSCAN vs scikit-learn, the dbscan package and ndimage.label (Table I)"

EXTENT = 15.0
METHODS = ("sklearn", "dbscan", "hexguide", "ndimage")
TITLES = {
    "sklearn": "scikit-learn DBSCAN",
    "dbscan": "dbscan package",
    "hexguide": "hexguide grid DBSCAN",
    "ndimage": "ndimage.label (8-conn.)",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--sizes",
        default="150,300,450,600,750,900",
        help="grid cells a side over the 15 m window, comma separated",
    )
    parser.add_argument("--k", type=int, default=1, help="reach in cells (eps = k * res)")
    parser.add_argument("--min-pts", type=int, default=3, help="DBSCAN min_pts")
    parser.add_argument("--seed", type=int, default=0, help="scene and noise seed")
    parser.add_argument("--repeat", type=int, default=50, help="timed calls of the grid methods")
    parser.add_argument(
        "--silhouette-sample",
        type=int,
        default=10000,
        help="SIL on a random sample of this many cells when a grid has more",
    )
    add_output_arguments(parser)


def sensor_like_grid(n: int, seed: int) -> tuple[NDArray[np.bool_], tuple[float, float], float]:
    """The clustering scene at n x n cells over 15 m, with edge noise, speckle and clutter."""
    from scipy import ndimage

    from ..sim.world import Box, Cylinder, World, clustering_scene

    res = EXTENT / n
    origin = (-0.5 * EXTENT, -0.5 * EXTENT)
    rng = np.random.default_rng([seed, n])
    # Small clutter clumps in world units, so they look the same at every resolution.
    clumps: list[Box | Cylinder] = []
    for _ in range(25):
        x, y = rng.uniform(-7.0, 7.0, size=2)
        clumps.append(Cylinder((float(x), float(y)), float(rng.uniform(0.03, 0.12)), 0.3))
    grid = clustering_scene(seed).occupancy(origin, res, (n, n))
    grid |= World(statics=tuple(clumps)).occupancy(origin, res, (n, n))
    # Mixed pixels: cells along obstacle edges flicker in and out.
    cross = ndimage.generate_binary_structure(2, 1)
    inner_edge = grid & ~ndimage.binary_erosion(grid, cross)
    outer_edge = ndimage.binary_dilation(grid, cross) & ~grid
    grid &= ~(inner_edge & (rng.random(grid.shape) < 0.08))
    grid |= outer_edge & (rng.random(grid.shape) < 0.08)
    # Isolated false returns, a fixed number per scene whatever the resolution.
    iy, ix = rng.integers(0, n, size=(2, 400))
    grid[iy, ix] = True
    return grid, origin, res


def _quality(
    points: NDArray[np.float64], labels: NDArray[np.int64], sample: int, seed: int
) -> tuple[float, float]:
    from sklearn.metrics import davies_bouldin_score, silhouette_score

    keep = labels >= 0
    x, y = points[keep], labels[keep]
    if len(np.unique(y)) < 2:
        return float("nan"), float("nan")
    dbi = float(davies_bouldin_score(x, y))
    size = sample if len(y) > sample else None
    sil = float(silhouette_score(x, y, sample_size=size, random_state=seed))
    return dbi, sil


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def run(args: argparse.Namespace) -> int:
    # One worker for the dbscan package's scheduler; it reads this when first imported.
    os.environ["PARLAY_NUM_THREADS"] = "1"
    try:
        import dbscan
        from sklearn.cluster import DBSCAN
        from threadpoolctl import threadpool_limits
    except ImportError as missing:
        print(
            f"hexguide: error: bench clustering needs the test extras ({missing.name} is "
            "missing): pip install 'hexguide[test]'",
            file=sys.stderr,
        )
        return 2
    from scipy import ndimage

    from ..perception.clustering import GridDbscan

    sizes = [int(s) for s in str(args.sizes).split(",") if s.strip()]
    if not sizes or min(sizes) < 2:
        raise ValueError(f"sizes must be grid sides >= 2, got {args.sizes!r}")
    if args.repeat < 1:
        raise ValueError(f"repeat must be >= 1, got {args.repeat}")
    k, min_pts = int(args.k), int(args.min_pts)
    clusterer = GridDbscan(k, min_pts)
    structure = np.ones((3, 3), dtype=bool)

    results: dict[str, Any] = {
        "benchmark": NAME,
        "machine": _cpu(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "k": k,
        "min_pts": min_pts,
        "extent_m": EXTENT,
        "silhouette_sample": args.silhouette_sample,
        "grids": [],
    }
    rows: list[list[Any]] = []
    ratio_rows: list[list[Any]] = []
    with threadpool_limits(limits=1):
        for n in sizes:
            grid, origin, res = sensor_like_grid(n, args.seed)
            cells = np.argwhere(grid)
            centres = np.c_[
                origin[0] + (cells[:, 1] + 0.5) * res, origin[1] + (cells[:, 0] + 0.5) * res
            ]
            # Neighbouring centres are exactly res apart on paper; the margin keeps rounding
            # from dropping them.
            eps = k * res * (1 + 1e-9)
            out = np.empty(grid.shape, dtype=np.int32)
            slow = 3 if n >= 600 else 5
            calls: dict[str, tuple[Callable[[], Any], int, int]] = {
                "sklearn": (
                    lambda x=centres, e=eps: (
                        DBSCAN(eps=e, min_samples=min_pts, n_jobs=1).fit(x).labels_
                    ),
                    slow,
                    1,
                ),
                "dbscan": (
                    lambda x=centres, e=eps: dbscan.DBSCAN(x, eps=e, min_samples=min_pts)[0],
                    10,
                    1,
                ),
                "hexguide": (lambda g=grid, o=out: clusterer(g, o), args.repeat, 5),
                "ndimage": (
                    lambda g=grid: ndimage.label(g, structure=structure)[0],
                    args.repeat,
                    5,
                ),
            }
            entry: dict[str, Any] = {
                "cells_a_side": n,
                "resolution_m": res,
                "occupied": len(cells),
                "methods": {},
            }
            for name in METHODS:
                call, repeat, warmup = calls[name]
                # The grid methods take well under a millisecond: at least 0.2 s of calls each.
                timing = measure(call, repeat=repeat, warmup=warmup, min_time=0.2 * (warmup > 1))
                labels = np.asarray(call())
                cell_labels = labels[grid] if labels.ndim == 2 else labels
                if name == "ndimage":
                    cell_labels = cell_labels - 1  # 0 is background there
                cell_labels = np.asarray(cell_labels, dtype=np.int64)
                dbi, sil = _quality(centres, cell_labels, args.silhouette_sample, args.seed)
                method = {
                    "timing": timing.to_dict(),
                    "clusters": int(cell_labels.max()) + 1 if len(cell_labels) else 0,
                    "noise": int(np.sum(cell_labels < 0)),
                    "dbi": dbi,
                    "sil": sil,
                }
                entry["methods"][name] = method
                rows.append(
                    [
                        f"{n}x{n}",
                        TITLES[name],
                        method["clusters"],
                        method["noise"],
                        round(dbi, 3),
                        round(sil, 3),
                        timing.median * 1e3,
                        timing.std * 1e3,
                        timing.samples,
                    ]
                )
            med = {name: entry["methods"][name]["timing"]["median"] for name in METHODS}
            entry["ratios"] = {
                "sklearn_over_hexguide": med["sklearn"] / med["hexguide"],
                "dbscan_over_hexguide": med["dbscan"] / med["hexguide"],
                "hexguide_over_ndimage": med["hexguide"] / med["ndimage"],
            }
            results["grids"].append(entry)
            ratio_rows.append(
                [
                    f"{n}x{n}",
                    len(cells),
                    round(entry["ratios"]["sklearn_over_hexguide"], 1),
                    round(entry["ratios"]["dbscan_over_hexguide"], 1),
                    round(entry["ratios"]["hexguide_over_ndimage"], 2),
                ]
            )

    sample_note = (
        f"SIL on a random sample of {args.silhouette_sample} cells where a grid has more; "
        "noise cells are left out of DBI and SIL."
    )
    table = "\n\n".join(
        [
            markdown_table(
                [
                    "grid",
                    "method",
                    "clusters",
                    "noise cells",
                    "DBI",
                    "SIL",
                    "median ms",
                    "std ms",
                    "calls",
                ],
                rows,
            ),
            markdown_table(
                [
                    "grid",
                    "occupied cells",
                    "sklearn / hexguide",
                    "dbscan / hexguide",
                    "hexguide / ndimage",
                ],
                ratio_rows,
            ),
            f"k = {k}, min_pts = {min_pts}, one thread. {sample_note}",
        ]
    )
    emit(results, table, args.json)
    return 0
