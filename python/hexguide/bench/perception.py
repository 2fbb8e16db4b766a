"""`hexguide bench perception`: the whole front end, one 32-line scan -> obstacle ellipses.

A robot walks at 0.6 m/s through the 15 m clustering scene (walls, box piles, poles, clutter,
pedestrians) while the simulated 32-line LiDAR scans at 10 Hz (57 600 rays, ~45 000 returns).
For each grid size the perception stage, in steady state (sliding window full), processes the
scans in turn; the median wall time of `Perception.process` and of each of its stages is
reported, with each stage's share. The peer, measured in the same run, is the same front end
written with numpy and scipy (crop, np.maximum.at, scipy.ndimage.sobel, eq. 24,
scipy.ndimage.label 8-connected) up to the labels; ellipses are hexguide's in both.
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..perception import STAGES, Perception, PerceptionConfig
from ..sim.lidar import Lidar
from ..sim.world import clustering_scene
from ._timing import add_output_arguments, emit, markdown_table, measure

NAME = "perception"
HELP = "whole perception front end (32-line cloud -> ellipses) per grid size"

#: Median targets of the issue, seconds, by cells a side.
TARGETS = {300: 2e-3, 900: 6e-3}
SPEED = 0.6
N_FRAMES = 20


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--sizes",
        default="150,300,450,600,750,900",
        help="grid cells a side over the 15 m window, comma separated",
    )
    parser.add_argument("--repeat", type=int, default=200, help="timed frames per size")
    parser.add_argument("--peer-repeat", type=int, default=20, help="timed frames of the peer")
    parser.add_argument("--seed", type=int, default=0, help="scene seed")
    add_output_arguments(parser)


def _frames(seed: int) -> list[tuple[NDArray[np.float32], tuple[float, float, float]]]:
    world = clustering_scene(seed)
    lidar = Lidar(seed=seed)
    frames = []
    for i in range(N_FRAMES):
        t = i * lidar.config.period
        pose = (-0.6 + SPEED * t, 0.0, 0.1)
        frames.append((lidar.scan(world, pose, t), pose))
    return frames


class _NumpyFrontEnd:
    """The peer: the same stages with numpy/scipy, up to cluster labels."""

    def __init__(self, config: PerceptionConfig) -> None:
        from scipy import ndimage

        self._ndimage = ndimage
        self.config = config
        self.history: list[NDArray[np.float64]] = []

    def process(self, cloud: NDArray[np.float32], pose: tuple[float, float, float]) -> Any:
        cfg = self.config
        ndimage = self._ndimage
        x, y, theta = pose
        n = cfg.grid_cells
        res = cfg.resolution
        x0 = round((x - 0.5 * n * res) / res) * res
        y0 = round((y - 0.5 * n * res) / res) * res
        p = cloud[np.isfinite(cloud).all(axis=1)].astype(np.float64)
        c, s = math.cos(theta), math.sin(theta)
        wx = c * p[:, 0] - s * p[:, 1] + x
        wy = s * p[:, 0] + c * p[:, 1] + y
        z = p[:, 2]
        keep = (
            (wx >= x0)
            & (wx < x0 + n * res)
            & (wy >= y0)
            & (wy < y0 + n * res)
            & (z >= cfg.z_min)
            & (z <= cfg.z_max)
        )
        world = np.stack([wx[keep], wy[keep], z[keep]], axis=1)
        points = np.concatenate([world, *self.history]) if self.history else world
        self.history.append(world[world[:, 2] <= cfg.history_max_height])
        self.history = self.history[-(cfg.n_scans - 1) :] if cfg.n_scans > 1 else []
        ix = np.floor((points[:, 0] - x0) / res).astype(np.intp)
        iy = np.floor((points[:, 1] - y0) / res).astype(np.intp)
        inside = (ix >= 0) & (ix < n) & (iy >= 0) & (iy < n)
        grid = np.full((n, n), -np.inf)
        np.maximum.at(grid, (iy[inside], ix[inside]), points[inside, 2])
        grid[np.isneginf(grid)] = np.nan
        slope = np.hypot(ndimage.sobel(grid, 0), ndimage.sobel(grid, 1)) / (8 * res)
        with np.errstate(invalid="ignore"):
            binary = ~np.isnan(grid) & ((grid > cfg.q_th) | (slope > cfg.s_th))
        labels, _ = ndimage.label(binary, structure=np.ones((3, 3)))
        return labels


def _bench_size(n: int, frames: list[Any], repeat: int, peer_repeat: int) -> dict[str, Any]:
    config = PerceptionConfig(resolution=15.0 / n)
    perception = Perception(config)
    for cloud, pose in frames:  # fill the sliding window and warm the caches
        perception.process(cloud, pose)
    stage_times: dict[str, list[float]] = {name: [] for name in STAGES}
    counter = [0]
    clusters: list[int] = []

    overheads: list[float] = []

    def frame() -> None:
        cloud, pose = frames[counter[0] % len(frames)]
        counter[0] += 1
        t0 = time.perf_counter()
        result = perception.process(cloud, pose)
        total = time.perf_counter() - t0
        for name in STAGES:
            stage_times[name].append(result.stage_seconds[name])
        overheads.append(total - sum(result.stage_seconds.values()))
        clusters.append(result.n_clusters)

    timing = measure(frame, repeat=repeat, warmup=0)
    stage_median = {name: statistics.median(v) for name, v in stage_times.items()}
    stage_sum = sum(stage_median.values())
    front_end = sum(stage_median[name] for name in STAGES if name != "ellipses")

    peer = _NumpyFrontEnd(config)
    for cloud, pose in frames[: config.n_scans]:
        peer.process(cloud, pose)
    peer_counter = [0]

    def peer_frame() -> None:
        cloud, pose = frames[peer_counter[0] % len(frames)]
        peer_counter[0] += 1
        peer.process(cloud, pose)

    peer_timing = measure(peer_frame, repeat=peer_repeat, warmup=1)
    target = TARGETS.get(n)
    return {
        "cells": n,
        "resolution": config.resolution,
        "median": timing.median,
        "std": timing.std,
        "p99": timing.p99,
        "samples": timing.samples,
        "stages": stage_median,
        "shares": {name: value / stage_sum for name, value in stage_median.items()},
        "overhead": statistics.median(overheads),
        "front_end_median": front_end,
        "peer_front_end_median": peer_timing.median,
        "speedup_vs_numpy": peer_timing.median / front_end,
        "clusters_median": statistics.median(clusters),
        "target": target,
        "meets_target": None if target is None else timing.median <= target,
    }


def run(args: argparse.Namespace) -> int:
    sizes = [int(s) for s in str(args.sizes).split(",") if s.strip()]
    if not sizes or min(sizes) < 3:
        raise ValueError(f"--sizes must be grid sizes >= 3, got {args.sizes!r}")
    if args.repeat < 1 or args.peer_repeat < 1:
        raise ValueError("--repeat and --peer-repeat must be >= 1")
    frames = _frames(int(args.seed))
    n_returns = statistics.median(int(np.isfinite(c).all(axis=1).sum()) for c, _ in frames)
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    rows = []
    results = []
    for n in sizes:
        r = _bench_size(n, frames, int(args.repeat), int(args.peer_repeat))
        results.append(r)
        shares = " / ".join(f"{100 * r['shares'][name]:.0f}" for name in STAGES)
        verdict = "" if r["target"] is None else ("yes" if r["meets_target"] else "NO")
        rows.append(
            [
                f"{n}x{n}",
                f"{r['resolution'] * 100:.2f} cm",
                f"{r['median'] * 1e3:.2f}",
                f"{r['std'] * 1e3:.2f}",
                shares,
                f"{r['overhead'] * 1e3:.2f}",
                f"{r['clusters_median']:.0f}",
                f"{r['peer_front_end_median'] * 1e3:.1f}",
                f"{r['speedup_vs_numpy']:.1f}x",
                "" if r["target"] is None else f"{r['target'] * 1e3:.0f} ms: {verdict}",
            ]
        )
    headers = [
        "grid",
        "cell",
        "median [ms]",
        "std [ms]",
        "share % (" + " / ".join(STAGES) + ")",
        "outside stages [ms]",
        "clusters",
        "numpy/scipy to labels [ms]",
        "ours vs numpy (to labels)",
        "target",
    ]
    table = (
        f"{len(frames[0][0])} rays per scan, median {n_returns:.0f} returns; "
        f"{started}; {platform.processor() or platform.machine()}, one thread\n\n"
        + markdown_table(headers, rows)
    )
    document = {
        "rays": len(frames[0][0]),
        "returns_median": n_returns,
        "date": started,
        "config": {
            k: v for k, v in PerceptionConfig().__dict__.items() if k not in ("resolution",)
        },
        "results": results,
    }
    emit(document, table, bool(args.json))
    return 0
