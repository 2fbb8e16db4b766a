"""`hexguide run perception-scenes`: the perception front end on random scenes it was not tuned
on, scanned by an independent LiDAR simulator (MuJoCo's ray caster, varied beam layouts, azimuth
steps, mounting heights, noise and dropout; hexguide.sim.mujoco_lidar), with ground truth
(hexguide.sim.scene_suite): posts, people (half of them walking), benches, a wall at a grazing
angle, an L-shaped corner, curbs of 0.10-0.30 m and, on flat ground, a drop-off of 0.10-0.30 m,
on flat, sloped (up to 1:12) and rough (+-2 cm) ground.

The robot walks straight for `--scans` scans at 10 Hz; the last scan is scored:

- recall: visible obstacles (at least 3 returns in the scan) with a return within one cell of
  an ellipse, by the range of their nearest return (within 7 m). What makes a step an obstacle
  is its edge: a curb's returns are those within 0.15 m of its outline (its face, and its top
  next to the edge), a drop-off's those of its upper level within 0.15 m of the edge; the top
  of a wide curb and the platform before a drop are ground;
- uncovered: obstacles with any return more than one cell outside every ellipse, counted by the
  range of their nearest such return: <= 3 m, 3-5 m, > 5 m;
- false obstacles: clusters none of whose ellipses comes within 0.15 m of an obstacle's
  footprint, per scene, by kind of ground;
- free area lost: the share of the truly free cells within 5 m (farther than one cell from
  every footprint; the ground beyond a drop-off is the drop-off's) inside an ellipse;
- ellipses reaching into the robot's footprint, and the largest ratio of an ellipse's area to
  its cells' area (cells finer than PerceptionConfig.min_cell counted as that wide), apart for
  the clusters no longer than min_split_length, which the cover leaves whole.

The same scans go through the front end as the paper describes it (eq. 24 on absolute heights
and the Sobel slope, grid DBSCAN k = 1, one minimum ellipse per cluster, a window of ground
only) for comparison.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import dataclass, field
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from .. import _core
from ..bench._timing import add_output_arguments, emit, markdown_table
from ..perception.stage import Perception, PerceptionConfig
from ..planning.cbf import ellipse_signed_distance
from ..sim.mujoco_lidar import MujocoLidar, MujocoScan
from ..sim.scene_suite import GROUNDS, SuiteScene, make_scene

NAME = "perception-scenes"
HELP = "perception front end on random scenes of an independent LiDAR simulator, with truth"

PERIOD = 0.1
EDGE_BAND = 0.15
FALSE_MARGIN = 0.15
FREE_RADIUS = 5.0
RECALL_RANGE = 7.0
RANGE_BINS = ((0.0, 3.0), (3.0, 5.0), (5.0, math.inf))
MIN_RETURNS = 3


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenes", type=int, default=120, help="scenes, a third of each ground")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--scans", type=int, default=12, help="scans per scene (10 Hz)")
    parser.add_argument("--resolution", type=float, default=0.05, help="grid cell (m)")
    parser.add_argument(
        "--no-baseline", action="store_true", help="skip the paper's front end for comparison"
    )
    add_output_arguments(parser)


class PaperFrontEnd:
    """The front end as the paper describes it, from the public kernels: elevation grid of the
    newest scan and the ground (z <= 0.05 m) of the last four, Sobel slope, eq. 24 with
    q_th = 0.15 m and s_th = 1, grid DBSCAN k = 1, min_pts = 3, one ellipse per cluster."""

    def __init__(self, resolution: float, window: float = 15.0) -> None:
        self.resolution = resolution
        self.window = window
        self.history: List[NDArray[np.float32]] = []

    def process(self, cloud: NDArray[np.float32], pose: Sequence[float]) -> NDArray[np.float64]:
        res = self.resolution
        x, y, theta = pose
        ox, oy, n = _core.centered_grid(x, y, self.window, res)
        size = n * res
        kept, _ = _core.crop_to_world(
            cloud, (x, y, theta), (ox + 0.5 * size, oy + 0.5 * size), size, -1.0, 2.0
        )
        grid = np.full((n, n), np.nan, dtype=np.float32)
        _core.accumulate_max(kept, (ox, oy), res, grid)
        for ground in self.history:
            _core.accumulate_max(ground, (ox, oy), res, grid, 0.05)
        self.history.append(_core.compact_ground(kept, (ox, oy), res, (n, n), 0.05))
        self.history = self.history[-4:]
        gradient = np.empty_like(grid)
        binary = np.zeros((n, n), dtype=bool)
        _core.gradient_and_binarize(grid, res, 0.15, 1.0, gradient, binary)
        labels = _core.grid_dbscan(binary, 1, 3)
        self.labels = labels
        self.origin = (ox, oy)
        return _core.cluster_ellipses(labels, ox, oy, res)


@dataclass
class SceneScore:
    """What one scene's last scan scored."""

    seed: int
    ground: str
    layout: str
    visible: List[Tuple[str, float, bool]] = field(default_factory=list)  # kind, range, found
    uncovered: List[Tuple[str, float]] = field(default_factory=list)  # kind, range of the return
    false_obstacles: int = 0
    free_lost: float = 0.0
    footprint_ellipses: int = 0
    worst_area_ratio: float = 0.0  # ellipses of clusters longer than min_split_length
    worst_short_area_ratio: float = 0.0  # those of shorter clusters (kept whole)
    ellipses: int = 0
    clusters: int = 0
    cap_reached: bool = False


def _inside_any(
    ellipses: NDArray[np.float64], xs: NDArray[np.float64], ys: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Whether each grid cell centre (xs (nx,), ys (ny,)) lies inside some ellipse."""
    inside = np.zeros((ys.size, xs.size), dtype=bool)
    res = xs[1] - xs[0]
    for cx, cy, a, b, th in ellipses:
        ix0, ix1 = np.searchsorted(xs, [cx - a - res, cx + a + res])
        iy0, iy1 = np.searchsorted(ys, [cy - a - res, cy + a + res])
        if ix0 >= ix1 or iy0 >= iy1:
            continue
        dx = xs[None, ix0:ix1] - cx
        dy = ys[iy0:iy1, None] - cy
        c, s = math.cos(th), math.sin(th)
        u = (c * dx + s * dy) / a
        v = (c * dy - s * dx) / b
        inside[iy0:iy1, ix0:ix1] |= u * u + v * v <= 1.0
    return inside


def _cell_of(
    xs: NDArray[np.float64], ys: NDArray[np.float64], x: float, y: float
) -> Tuple[int, int]:
    return int(np.clip(np.searchsorted(ys, y), 0, ys.size - 1)), int(
        np.clip(np.searchsorted(xs, x), 0, xs.size - 1)
    )


def score(
    scene: SuiteScene,
    t: float,
    points_world: NDArray[np.float64],
    labels: NDArray[np.int64],
    ellipses: NDArray[np.float64],
    clusters: NDArray[np.int64],
    resolution: float,
) -> SceneScore:
    """The scores of one scan: `points_world` (n, 2) the returns' world (x, y) with their truth
    `labels`, `ellipses` (m, 5) and the cluster of each."""
    x, y, _ = scene.pose(t)
    result = SceneScore(scene.seed, scene.ground, scene.sensor.layout)
    m = ellipses.shape[0]
    result.ellipses = m
    result.clusters = int(np.unique(clusters).size) if m else 0
    for j, obstacle in enumerate(scene.obstacles):
        mine = points_world[labels == j]
        if obstacle.edge is not None and mine.size:
            mine = mine[obstacle.edge(mine[:, 0], mine[:, 1]) <= EDGE_BAND]
        if mine.shape[0] < MIN_RETURNS:
            continue
        ranges = np.hypot(mine[:, 0] - x, mine[:, 1] - y)
        if m:
            gap = ellipse_signed_distance(mine[:, None, :], ellipses[None, :, :]).min(axis=1)
        else:
            gap = np.full(mine.shape[0], np.inf)
        result.visible.append((obstacle.kind, float(ranges.min()), bool((gap <= resolution).any())))
        outside = gap > resolution
        if outside.any():
            result.uncovered.append((obstacle.kind, float(ranges[outside].min())))
    # Truth on a grid of the scored resolution around the robot.
    half = 7.5
    xs = x - half + (np.arange(round(2 * half / resolution)) + 0.5) * resolution
    ys = y - half + (np.arange(round(2 * half / resolution)) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    truth = np.zeros(gx.shape, dtype=bool)
    for obstacle in scene.obstacles:
        truth |= obstacle.occupies(gx, gy, t)
    covered = _inside_any(ellipses, xs, ys) if m else np.zeros_like(truth)
    near_truth = ndimage.binary_dilation(
        truth, structure=_disc(FALSE_MARGIN, resolution), border_value=0
    )
    not_free = ndimage.binary_dilation(truth, structure=_disc(resolution, resolution))
    free = (~not_free) & (np.hypot(gx - x, gy - y) <= FREE_RADIUS)
    result.free_lost = float(covered[free].mean()) if free.any() else 0.0
    true_clusters = set()
    for k in range(m):
        cx, cy = ellipses[k, :2]
        one = _inside_any(ellipses[k : k + 1], xs, ys)
        i, jx = _cell_of(xs, ys, cx, cy)
        if (one & near_truth).any() or near_truth[i, jx]:
            true_clusters.add(int(clusters[k]))
    result.false_obstacles = len(set(int(c) for c in clusters) - true_clusters)
    if m:
        to_robot = ellipse_signed_distance(np.array([[x, y]]), ellipses)
        result.footprint_ellipses = int((to_robot < 0.3).sum())
    return result


def _disc(radius: float, resolution: float) -> NDArray[np.bool_]:
    k = max(1, math.ceil(radius / resolution))
    yy, xx = np.mgrid[-k : k + 1, -k : k + 1]
    return np.hypot(xx, yy) * resolution <= radius + 1e-9


@dataclass
class SceneRun:
    ours: SceneScore
    paper: Optional[SceneScore]
    seconds: float


def scene_scans(
    scene: SuiteScene, seed: int, scans: int
) -> Iterator[Tuple[float, Tuple[float, float, float], MujocoScan]]:
    """(time, the robot's pose, its MuJoCo scan) of `scene`, one every PERIOD s, the walkers
    moved along their straight lines (the LiDAR's noise seeded by `seed`)."""
    lidar = MujocoLidar(scene.geoms, scene.sensor, seed=seed)
    walkers = {index: (start, velocity) for index, start, velocity in scene.walkers}
    mocap = [g.label for g in scene.geoms if g.mocap]
    for k in range(scans):
        t = k * PERIOD
        for body, label in enumerate(mocap):
            start, velocity = walkers[label]
            lidar.move(body, (start[0] + velocity[0] * t, start[1] + velocity[1] * t, start[2]))
        pose = scene.pose(t)
        yield t, pose, lidar.scan(pose, scene.ground_height(pose[0], pose[1]))


def run_scene(
    seed: int,
    scans: int = 12,
    resolution: float = 0.05,
    baseline: bool = True,
    overrides: Optional[Dict[str, Any]] = None,
) -> SceneRun:
    """Scan one scene for `scans` scans and score the last with both front ends; `overrides`
    are PerceptionConfig fields to change (the sensor height is the scene's)."""
    started = time.perf_counter()
    scene = make_scene(seed)
    config = PerceptionConfig(
        resolution=resolution, sensor_height=scene.sensor.mount_height, **(overrides or {})
    )
    ours = Perception(config)
    paper = PaperFrontEnd(resolution) if baseline else None
    result = None
    paper_ellipses = None
    # the last scan, its time and pose are scored below
    for t, pose, scan in scene_scans(scene, seed, scans):  # noqa: B007
        result = ours.process(scan.points, pose)
        if paper is not None:
            paper_ellipses = paper.process(scan.points, pose)
    assert result is not None
    x, y, theta = pose
    c, s = math.cos(theta), math.sin(theta)
    ok = np.isfinite(scan.points).all(axis=1)
    p = scan.points[ok].astype(np.float64)
    world = np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)
    labels = scan.labels[ok]
    mine = score(
        scene,
        t,
        world,
        labels,
        result.ellipses,
        result.ellipse_clusters.astype(np.int64),
        resolution,
    )
    mine.cap_reached = result.cap_reached
    if result.n_ellipses:
        area = math.pi * result.ellipses[:, 2] * result.ellipses[:, 3]
        cell = max(resolution, config.min_cell)
        ratio = area / (result.ellipse_cells * cell * cell)
        # A cluster's length is that of its own minimum ellipse, as the cover measures it.
        whole = _core.cluster_ellipses(np.array(result.labels), *result.origin, resolution)
        short = 2.0 * whole[result.ellipse_clusters, 2:4].max(axis=1) <= config.min_split_length
        mine.worst_area_ratio = float(ratio[~short].max(initial=0.0))
        mine.worst_short_area_ratio = float(ratio[short].max(initial=0.0))
    theirs = None
    if paper is not None and paper_ellipses is not None:
        theirs = score(
            scene,
            t,
            world,
            labels,
            paper_ellipses,
            np.arange(paper_ellipses.shape[0], dtype=np.int64),
            resolution,
        )
    return SceneRun(mine, theirs, time.perf_counter() - started)


def summarize(scores: Sequence[SceneScore]) -> Dict[str, Any]:
    """The figures of the table from per-scene scores."""
    visible = [v for s in scores for v in s.visible]
    near = [v for v in visible if v[1] <= RECALL_RANGE]
    uncovered = [u for s in scores for u in s.uncovered]
    bins = {f"{lo:g}-{hi:g}": sum(1 for _, r in uncovered if lo <= r < hi) for lo, hi in RANGE_BINS}
    false_by_ground = {g: [s.false_obstacles for s in scores if s.ground == g] for g in GROUNDS}
    by_kind: Dict[str, List[int]] = {}
    for kind, _range, found in near:
        by_kind.setdefault(kind, []).append(int(found))
    return {
        "scenes": len(scores),
        "visible_within_7m": len(near),
        "recall_within_7m": (sum(f for _, _, f in near) / len(near)) if near else 1.0,
        "recall_by_kind": {k: sum(v) / len(v) for k, v in sorted(by_kind.items())},
        "uncovered_by_range": bins,
        "uncovered_kinds_within_5m": sorted(k for k, r in uncovered if r < 5.0),
        "false_per_scene": {g: (sum(v) / len(v) if v else 0.0) for g, v in false_by_ground.items()},
        "free_lost_median": statistics.median(s.free_lost for s in scores) if scores else 0.0,
        "free_lost_p90": float(np.percentile([s.free_lost for s in scores], 90)) if scores else 0.0,
        "footprint_ellipses": sum(s.footprint_ellipses for s in scores),
        "worst_area_ratio": max((s.worst_area_ratio for s in scores), default=0.0),
        "worst_short_area_ratio": max((s.worst_short_area_ratio for s in scores), default=0.0),
        "cap_reached": sum(1 for s in scores if s.cap_reached),
        "ellipses_median": statistics.median(s.ellipses for s in scores) if scores else 0,
    }


def run(args: argparse.Namespace) -> int:
    if args.scenes < 1 or args.scans < 1:
        raise ValueError("--scenes and --scans must be >= 1")
    if not args.resolution > 0:
        raise ValueError("--resolution must be > 0")
    runs = [
        run_scene(seed, args.scans, args.resolution, not args.no_baseline)
        for seed in range(args.first_seed, args.first_seed + args.scenes)
    ]
    ours = summarize([r.ours for r in runs])
    papers = [r.paper for r in runs if r.paper is not None]
    paper = summarize(papers) if papers else None
    headers = ["front end", "recall <= 7 m", "uncovered <= 3 / 3-5 / > 5 m"]
    headers += [f"false per scene ({g})" for g in GROUNDS]
    headers += ["free lost <= 5 m (median / p90)", "in footprint", "ellipses (median)"]

    def row(name: str, s: Dict[str, Any]) -> List[str]:
        u = s["uncovered_by_range"]
        return [
            name,
            f"{s['recall_within_7m']:.3f} ({s['visible_within_7m']})",
            " / ".join(str(v) for v in u.values()),
            *[f"{s['false_per_scene'][g]:.2f}" for g in GROUNDS],
            f"{100 * s['free_lost_median']:.1f} % / {100 * s['free_lost_p90']:.1f} %",
            str(s["footprint_ellipses"]),
            f"{s['ellipses_median']:.0f}",
        ]

    rows = [row("hexguide", ours)]
    if paper is not None:
        rows.append(row("paper (eq. 24, one ellipse per cluster)", paper))
    table = (
        f"{len(runs)} scenes (seeds {args.first_seed}..{args.first_seed + args.scenes - 1}), "
        f"{args.scans} scans each, {args.resolution * 100:g} cm cells; largest ellipse area / "
        f"its cells' area {ours['worst_area_ratio']:.2f} (clusters no longer than "
        f"{PerceptionConfig().min_split_length:g} m, kept whole: "
        f"{ours['worst_short_area_ratio']:.2f}); ellipse cap "
        f"{PerceptionConfig().max_ellipses} reached in {ours['cap_reached']} scenes; "
        f"{statistics.mean(r.seconds for r in runs):.1f} s per scene\n\n"
        + markdown_table(headers, rows)
    )
    emit({"ours": ours, "paper": paper, "scenes": len(runs)}, table, bool(args.json))
    return 0
