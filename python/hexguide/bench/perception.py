"""`hexguide bench perception`: the whole front end, one 32-line scan -> obstacle ellipses.

A robot walks at 0.6 m/s through the 15 m clustering scene (walls, box piles, poles, clutter,
pedestrians) while the simulated 32-line LiDAR scans at 10 Hz (57 600 rays, ~45 000 returns).
For each grid size the perception stage, in steady state (its memories full), processes the
scans in turn; the median wall time of `Perception.process` and of each of its stages is
reported, with each stage's share, the clusters and the ellipses. The peer, measured in the same
run, is the front end as the paper describes it written with numpy and scipy (crop,
np.maximum.at with a window of ground, scipy.ndimage.sobel, eq. 24, scipy.ndimage.label
8-connected) up to the labels.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import platform
import statistics
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..perception.stage import STAGES, Perception, PerceptionConfig
from ..sim.lidar import Lidar
from ..sim.world import clustering_scene
from ._timing import add_output_arguments, emit, markdown_table, measure, summarize

NAME = "perception"
HELP = "whole perception front end (32-line cloud -> ellipses) per grid size"

#: Median targets of the issue, seconds, by cells a side.
TARGETS = {300: 2e-3, 900: 6e-3}
SPEED = 0.6
N_FRAMES = 20
# The paper's front end: eq. 24 thresholds and a window of ground (z <= 0.05 m) of 5 scans.
PAPER_Q_TH = 0.15
PAPER_S_TH = 1.0
PAPER_GROUND = 0.05
PAPER_SCANS = 5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--sizes",
        default="150,300,450,600,750,900",
        help="grid cells a side over the 15 m window, comma separated",
    )
    parser.add_argument("--repeat", type=int, default=200, help="timed frames per size")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds over the sizes")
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
        self.history.append(world[world[:, 2] <= PAPER_GROUND])
        self.history = self.history[-(PAPER_SCANS - 1) :]
        ix = np.floor((points[:, 0] - x0) / res).astype(np.intp)
        iy = np.floor((points[:, 1] - y0) / res).astype(np.intp)
        inside = (ix >= 0) & (ix < n) & (iy >= 0) & (iy < n)
        grid = np.full((n, n), -np.inf)
        np.maximum.at(grid, (iy[inside], ix[inside]), points[inside, 2])
        grid[np.isneginf(grid)] = np.nan
        slope = np.hypot(ndimage.sobel(grid, 0), ndimage.sobel(grid, 1)) / (8 * res)
        with np.errstate(invalid="ignore"):
            binary = ~np.isnan(grid) & ((grid > PAPER_Q_TH) | (slope > PAPER_S_TH))
        labels, _ = ndimage.label(binary, structure=np.ones((3, 3)))
        return labels


class _Size:
    """One grid size: its perception stage in steady state and the samples taken so far."""

    def __init__(self, n: int, frames: list[Any]) -> None:
        self.n = n
        self.frames = frames
        self.config = PerceptionConfig(resolution=15.0 / n)
        self.perception = Perception(self.config)
        for cloud, pose in frames:  # fill the sliding window and warm the caches
            self.perception.process(cloud, pose)
        self.counter = 0
        self.totals: list[float] = []
        self.rounds: list[list[float]] = []
        self.stages: dict[str, list[float]] = {name: [] for name in STAGES}
        self.overheads: list[float] = []
        self.clusters: list[int] = []
        self.ellipses: list[int] = []

    def run_round(self, repeat: int) -> None:
        gc_was_enabled = gc.isenabled()
        gc.disable()
        samples = []
        try:
            for _ in range(repeat):
                cloud, pose = self.frames[self.counter % len(self.frames)]
                self.counter += 1
                t0 = time.perf_counter()
                result = self.perception.process(cloud, pose)
                total = time.perf_counter() - t0
                samples.append(total)
                for name in STAGES:
                    self.stages[name].append(result.stage_seconds[name])
                self.overheads.append(total - sum(result.stage_seconds.values()))
                self.clusters.append(result.n_clusters)
                self.ellipses.append(result.n_ellipses)
        finally:
            if gc_was_enabled:
                gc.enable()
        self.totals += samples
        self.rounds.append(samples)

    def summary(self, peer_repeat: int) -> dict[str, Any]:
        timing = summarize(self.totals)
        stage_median = {name: statistics.median(v) for name, v in self.stages.items()}
        stage_sum = sum(stage_median.values())
        front_end = sum(stage_median.values())
        peer = _NumpyFrontEnd(self.config)
        for cloud, pose in self.frames[:PAPER_SCANS]:
            peer.process(cloud, pose)
        peer_counter = [0]

        def peer_frame() -> None:
            cloud, pose = self.frames[peer_counter[0] % len(self.frames)]
            peer_counter[0] += 1
            peer.process(cloud, pose)

        peer_timing = measure(peer_frame, repeat=peer_repeat, warmup=1)
        target = TARGETS.get(self.n)
        best_round = min(statistics.median(r) for r in self.rounds)
        return {
            "cells": self.n,
            "resolution": self.config.resolution,
            "median": timing.median,
            "best_round_median": best_round,
            "std": timing.std,
            "p99": timing.p99,
            "samples": timing.samples,
            "stages": stage_median,
            "shares": {name: value / stage_sum for name, value in stage_median.items()},
            "overhead": statistics.median(self.overheads),
            "front_end_median": front_end,
            "peer_front_end_median": peer_timing.median,
            "speedup_vs_numpy": peer_timing.median / timing.median,
            "clusters_median": statistics.median(self.clusters),
            "ellipses_median": statistics.median(self.ellipses),
            "target": target,
            "meets_target": None if target is None else timing.median <= target,
        }


def run(args: argparse.Namespace) -> int:
    sizes = [int(s) for s in str(args.sizes).split(",") if s.strip()]
    if not sizes or min(sizes) < 3:
        raise ValueError(f"--sizes must be grid sizes >= 3, got {args.sizes!r}")
    if args.repeat < 1 or args.peer_repeat < 1 or args.rounds < 1:
        raise ValueError("--repeat, --rounds and --peer-repeat must be >= 1")
    frames = _frames(int(args.seed))
    n_returns = statistics.median(int(np.isfinite(c).all(axis=1).sum()) for c, _ in frames)
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    # Sizes are sampled in interleaved rounds, so that load from other jobs on a shared
    # machine falls on all of them alike.
    benches = [_Size(n, frames) for n in sizes]
    per_round = max(1, int(args.repeat) // int(args.rounds))
    for _ in range(int(args.rounds)):
        for bench in benches:
            bench.run_round(per_round)
    rows = []
    results = []
    for bench in benches:
        n = bench.n
        r = bench.summary(int(args.peer_repeat))
        results.append(r)
        shares = " / ".join(f"{100 * r['shares'][name]:.0f}" for name in STAGES)
        verdict = "" if r["target"] is None else ("yes" if r["meets_target"] else "NO")
        rows.append(
            [
                f"{n}x{n}",
                f"{r['resolution'] * 100:.2f} cm",
                f"{r['median'] * 1e3:.2f}",
                f"{r['best_round_median'] * 1e3:.2f}",
                f"{r['std'] * 1e3:.2f}",
                shares,
                f"{r['overhead'] * 1e3:.2f}",
                f"{r['clusters_median']:.0f}",
                f"{r['ellipses_median']:.0f}",
                f"{r['peer_front_end_median'] * 1e3:.1f}",
                f"{r['speedup_vs_numpy']:.1f}x",
                "" if r["target"] is None else f"{r['target'] * 1e3:.0f} ms: {verdict}",
            ]
        )
    headers = [
        "grid",
        "cell",
        "median [ms]",
        "best round [ms]",
        "std [ms]",
        "share % (" + " / ".join(STAGES) + ")",
        "outside stages [ms]",
        "clusters",
        "ellipses",
        "paper's front end in numpy/scipy, to labels [ms]",
        "ours (to ellipses) vs it",
        "target",
    ]
    load = os.getloadavg()
    table = (
        f"{len(frames[0][0])} rays per scan, median {n_returns:.0f} returns; "
        f"{started}; {platform.processor() or platform.machine()}, one thread; "
        f"load average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} (1/5/15 min) at the end\n\n"
        + markdown_table(headers, rows)
    )
    document = {
        "rays": len(frames[0][0]),
        "returns_median": n_returns,
        "date": started,
        "load_average": load,
        "config": {
            k: v for k, v in PerceptionConfig().__dict__.items() if k not in ("resolution",)
        },
        "results": results,
    }
    emit(document, table, bool(args.json))
    return 0
