"""`hexguide demo`: the main job, the paper's Q4 end to end, and the perception front end.

First the closed loop: scenario q4 (a pedestrian at 1.5 m/s heading for the user while the
robot guides them along a route, then the user pulls the robot to slow down) runs through the
whole GuideController — simulated LiDAR points, perception, tracking, FC-MPC with robot-user
CBFs; the user's forces through joint torques and the RLS — and its metrics are printed; the
figures are the trajectory with predicted ellipses and arrows, commands against forces, and
the clearances over time for three safe distances. Then the perception front end on the
clustering scene: the last scan's elevation, slope and binary grids, clusters and ellipses.
Everything is written into the output directory.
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


def _closed_loop(out: str, seed: int) -> bool:
    from .experiments.scenario import metrics_table, timed_trial
    from .sim import plots
    from .sim.scenario import load_scenario
    from .sim.trial import run_trial

    scenario = load_scenario("q4", seed=None)
    result, metrics = timed_trial(scenario, seed, keep_records=True)
    assert result.records is not None
    title = f"q4, {result.cbf}, seed {seed}: {result.metrics.cause}"
    print(title)
    print(metrics_table(metrics))
    paths = [
        plots.trajectory_figure(
            result.records,
            result.statics,
            result.route,
            os.path.join(out, "q4_trajectory.png"),
            title,
        ),
        plots.forces_figure(result.records, os.path.join(out, "q4_forces.png"), title),
    ]
    runs = {}
    for d_safe in (0.35, 0.5, 0.65):
        variant = scenario.with_config({"mpc": {"d_safe_robot": d_safe, "d_safe_user": d_safe}})
        runs[f"d_safe {d_safe:.2f} m"] = run_trial(variant, seed, keep_records=True).records
    paths.append(
        plots.distance_figure(
            runs, os.path.join(out, "q4_clearance.png"), "q4: clearance for three safe distances"
        )
    )
    for path in paths:
        print(f"wrote {path}")
    return result.metrics.success


def run(args: argparse.Namespace) -> int:
    out = str(args.out)
    seed = int(args.seed)
    os.makedirs(out, exist_ok=True)
    success = _closed_loop(out, seed)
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
    return 0 if success else 1
