"""`hexguide demo`: the perception front end on a simulated scene.

The robot walks at 0.6 m/s through a 15 m scene of walls, box piles, poles, clutter and
pedestrians while a 32-line LiDAR scans it at 10 Hz; the perception stage turns the last scan
(with the ground remembered from the previous ones) into elevation, slope and binary grids,
clusters and obstacle ellipses. Writes `perception.png` into the output directory and prints a
summary.
"""

from __future__ import annotations

import argparse
import math
import os
from typing import Any

import numpy as np

from .perception import Perception, PerceptionConfig, PerceptionResult
from .sim.lidar import Lidar
from .sim.world import Box, Cylinder, World, clustering_scene

SPEED = 0.6  # m/s along x
N_SCANS = 5


def _footprint_outline(shape: Box | Cylinder) -> np.ndarray:
    if isinstance(shape, Cylinder):
        angle = np.linspace(0.0, 2.0 * math.pi, 33)
        return np.stack(
            [
                shape.center[0] + shape.radius * np.cos(angle),
                shape.center[1] + shape.radius * np.sin(angle),
            ],
            axis=1,
        )
    hx, hy = 0.5 * shape.size[0], 0.5 * shape.size[1]
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    c, s = math.cos(shape.yaw), math.sin(shape.yaw)
    rotation = np.array([[c, -s], [s, c]])
    return corners @ rotation.T + np.asarray(shape.center)


def _ellipse_outline(ellipse: np.ndarray) -> np.ndarray:
    cx, cy, a, b, theta = ellipse
    angle = np.linspace(0.0, 2.0 * math.pi, 65)
    u, v = a * np.cos(angle), b * np.sin(angle)
    c, s = math.cos(theta), math.sin(theta)
    return np.stack([cx + c * u - s * v, cy + s * u + c * v], axis=1)


def _plot(result: PerceptionResult, world: World, t: float, pose: Any, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    n = result.elevation.shape[0]
    x0, y0 = result.origin
    extent = (x0, x0 + n * result.resolution, y0, y0 + n * result.resolution)
    fig, axes = plt.subplots(2, 2, figsize=(13, 12), constrained_layout=True)
    style = {"origin": "lower", "extent": extent, "interpolation": "nearest"}

    ax = axes[0, 0]
    cmap = plt.get_cmap("viridis").copy()
    cmap.set_bad("0.85")
    image = ax.imshow(
        np.ma.masked_invalid(result.elevation), cmap=cmap, vmin=0.0, vmax=2.0, **style
    )
    fig.colorbar(image, ax=ax, shrink=0.8, label="max z per cell [m] (grey: unknown)")
    ax.set_title("elevation grid Q")

    ax = axes[0, 1]
    ax.imshow(result.binary, cmap=ListedColormap(["white", "black"]), **style)
    ax.set_title(f"binary grid G (eq. 24): {int(result.binary.sum())} obstacle cells")

    ax = axes[1, 0]
    labels = np.ma.masked_less(result.labels, 0)
    ax.imshow(np.zeros_like(result.binary), cmap=ListedColormap(["white"]), **style)
    ax.imshow(labels % 20, cmap="tab20", vmin=0, vmax=19, **style)
    ax.set_title(f"grid DBSCAN clusters: {result.n_clusters}")

    ax = axes[1, 1]
    ax.imshow(result.binary, cmap=ListedColormap(["white", "0.6"]), **style)
    for shape in world.shapes_at(t):
        outline = _footprint_outline(shape)
        ax.plot(outline[:, 0], outline[:, 1], color="tab:blue", linewidth=1.0)
    for ellipse in result.ellipses:
        outline = _ellipse_outline(ellipse)
        ax.plot(outline[:, 0], outline[:, 1], color="tab:red", linewidth=1.2)
    ax.set_title("ellipses (red) over true footprints (blue)")

    for ax in axes.ravel():
        ax.plot(
            pose[0],
            pose[1],
            marker=(3, 0, math.degrees(pose[2]) - 90),
            color="tab:orange",
            markersize=12,
        )
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.suptitle(
        f"perception front end: {result.n_points} LiDAR rays, {result.n_non_finite} no-returns, "
        f"{n}x{n} cells of {result.resolution * 100:.1f} cm, {result.n_clusters} obstacles"
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    out = str(args.out)
    seed = int(args.seed)
    os.makedirs(out, exist_ok=True)
    world = clustering_scene(seed)
    lidar = Lidar(seed=seed)
    perception = Perception(PerceptionConfig())
    period = lidar.config.period
    result = None
    pose = (0.0, 0.0, 0.0)
    t = 0.0
    for i in range(N_SCANS):
        t = i * period
        pose = (-0.6 + SPEED * t, 0.0, 0.0)
        cloud = lidar.scan(world, pose, t)
        result = perception.process(cloud, pose)
    assert result is not None
    path = os.path.join(out, "perception.png")
    _plot(result, world, t, pose, path)
    stages = ", ".join(f"{k} {v * 1e3:.2f} ms" for k, v in result.stage_seconds.items())
    n_static, n_people = len(world.statics), len(world.pedestrians)
    print(f"scene seed {seed}: {n_static} static shapes, {n_people} pedestrians")
    print(
        f"last scan: {result.n_points} rays, {result.n_non_finite} no-returns dropped, "
        f"{result.n_kept} points in the local map, {result.n_history} remembered ground points"
    )
    print(
        f"grid {result.elevation.shape[1]}x{result.elevation.shape[0]} at "
        f"{result.resolution:.3f} m: {int(np.isfinite(result.elevation).sum())} known cells, "
        f"{int(result.binary.sum())} obstacle cells, {result.n_clusters} clusters"
    )
    print(f"stage times: {stages}")
    print(f"wrote {path}")
    return 0
