"""`hexguide bench route`: the route search on 2000 x 2000 grids, goal reachable and not.

Maps (5 cm cells, a 100 m square): `blocks`, a campus of rectangular buildings with corridors
between them; `blocks-walled`, the same with the goal's corner sealed off, so the goal is
unreachable; `clutter`, 5 % of the cells blocked at random, the many-detour case; and
`clutter-split`, the clutter cut in two by a wall, unreachable with both halves large.
Start and goal are opposite corners.

Timed: `astar` as the route planner calls it (jump point search, the default), the same call
with `method="astar"` (plain A*), each as the median wall time of `--repeat` calls and the
median CPU time of the same calls (on a shared machine the CPU time is what the search itself
costs; the wall time includes waiting for a core). The peer, timed once per map in the same
run, is scipy's compiled Dijkstra
(`scipy.sparse.csgraph.dijkstra` from the start with `min_only`) on the same 8-connected graph
without corner cutting; building its sparse graph is not timed. The costs must agree.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any, Dict, List, Tuple

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..planning.route import astar
from ._timing import add_output_arguments, emit, markdown_table

NAME = "route"
HELP = "route search on a 2000 x 2000 grid (reachable and unreachable goals) vs scipy's Dijkstra"
TARGET_MS = 100.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--size", type=int, default=2000, help="grid side (cells)")
    parser.add_argument("--repeat", type=int, default=7, help="timed searches per map")
    parser.add_argument("--no-peer", action="store_true", help="skip scipy's Dijkstra")
    parser.add_argument("--seed", type=int, default=0)
    add_output_arguments(parser)


def make_maps(size: int, seed: int) -> Dict[str, np.ndarray]:
    """The free-cell grids of the benchmark, start (0, 0) and goal (size-1, size-1) free."""
    rng = np.random.default_rng(seed)
    blocks = np.ones((size, size), dtype=bool)
    pitch = max(size // 20, 4)
    for iy in range(pitch // 2, size - pitch, pitch):
        for ix in range(pitch // 2, size - pitch, pitch):
            h, w = rng.integers(pitch // 3, pitch - 2, 2)
            blocks[iy : iy + h, ix : ix + w] = False
    walled = blocks.copy()
    corner = max(size // 40, 3)
    walled[size - corner - 1, size - corner - 1 :] = False
    walled[size - corner - 1 :, size - corner - 1] = False
    clutter = rng.random((size, size)) >= 0.05
    split = clutter.copy()
    split[:, size // 2] = False
    maps = {"blocks": blocks, "blocks-walled": walled, "clutter": clutter, "clutter-split": split}
    for grid in maps.values():
        grid[0, 0] = grid[-1, -1] = True
    return maps


def _scipy_peer(
    free: np.ndarray, start: Tuple[int, int], goal: Tuple[int, int]
) -> Tuple[float, float]:
    """The shortest path length by scipy's Dijkstra, and the seconds the search took."""
    ny, nx = free.shape
    index = np.arange(ny * nx).reshape(ny, nx)
    rows: List[np.ndarray] = []
    cols: List[np.ndarray] = []
    weights: List[np.ndarray] = []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = free[: ny - dy, max(0, -dx) : nx - max(0, dx)]
        b = free[dy:, max(0, dx) : nx - max(0, -dx) or None]
        ok = a & b
        if dy and dx:  # both orthogonal cells between them free
            side1 = free[: ny - dy, max(0, dx) : nx - max(0, -dx) or None]
            side2 = free[dy:, max(0, -dx) : nx - max(0, dx)]
            ok &= side1 & side2
        src = index[: ny - dy, max(0, -dx) : nx - max(0, dx)][ok]
        dst = index[dy:, max(0, dx) : nx - max(0, -dx) or None][ok]
        rows.append(src)
        cols.append(dst)
        weights.append(np.full(src.size, math.hypot(dy, dx)))
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(ny * nx, ny * nx),
    ).tocsr()
    started = time.perf_counter()
    distance = dijkstra(graph, directed=False, indices=start[0] * nx + start[1], min_only=True)
    elapsed = time.perf_counter() - started
    return float(distance[goal[0] * nx + goal[1]]), elapsed


def _timed(call: Any, repeat: int) -> Tuple[float, float]:
    """Median wall and CPU seconds of `repeat` calls after one warm-up."""
    call()
    wall, cpu = [], []
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        call()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


def run(args: argparse.Namespace) -> int:
    size = int(args.size)
    if size < 4:
        raise ValueError(f"--size must be >= 4, got {size}")
    if int(args.repeat) < 1:
        raise ValueError(f"--repeat must be >= 1, got {args.repeat}")
    maps = make_maps(size, int(args.seed))
    start, goal = (0, 0), (size - 1, size - 1)
    rows = []
    results: Dict[str, Any] = {"size": size, "target_ms": TARGET_MS, "maps": {}}
    for name, free in maps.items():
        cost = astar(free, start, goal)[1]
        plain_cost = astar(free, start, goal, method="astar")[1]
        wall, cpu = _timed(lambda free=free: astar(free, start, goal), int(args.repeat))
        plain_wall, _ = _timed(
            lambda free=free: astar(free, start, goal, method="astar"), int(args.repeat)
        )
        entry: Dict[str, Any] = {
            "reachable": math.isfinite(cost),
            "cost": cost,
            "jps_median_ms": wall * 1e3,
            "jps_cpu_median_ms": cpu * 1e3,
            "astar_median_ms": plain_wall * 1e3,
            "within_target": wall * 1e3 <= TARGET_MS,
            "astar_same_cost": (math.isinf(cost) and math.isinf(plain_cost))
            or abs(cost - plain_cost) <= 1e-9 * max(1.0, cost),
        }
        peer_ms = math.nan
        if not args.no_peer:
            peer_cost, peer_s = _scipy_peer(free, start, goal)
            peer_ms = peer_s * 1e3
            entry["scipy_ms"] = peer_ms
            entry["costs_agree"] = (math.isinf(cost) and math.isinf(peer_cost)) or abs(
                cost - peer_cost
            ) <= 1e-9 * max(1.0, peer_cost)
        results["maps"][name] = entry
        rows.append(
            [
                name,
                "yes" if entry["reachable"] else "no",
                wall * 1e3,
                cpu * 1e3,
                plain_wall * 1e3,
                peer_ms,
                peer_ms / (wall * 1e3),
                "met" if entry["within_target"] else "NOT met",
                entry.get("costs_agree", "-") and entry["astar_same_cost"],
            ]
        )
    table = markdown_table(
        [
            "map",
            "reachable",
            "jump point search (ms)",
            "its CPU time (ms)",
            "plain A* (ms)",
            "scipy Dijkstra (ms)",
            "Dijkstra / JPS",
            f"<= {TARGET_MS:g} ms",
            "same cost",
        ],
        rows,
    )
    load = os.getloadavg()
    table += (
        f"\n\n{size} x {size} cells, start (0, 0), goal ({size - 1}, {size - 1}); medians of "
        f"{args.repeat} calls; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    )
    results["load_average"] = list(load)
    emit(results, table, args.json)
    return 0
