"""Figures of closed-loop trials: the top-down trajectory with predicted ellipses and the force
and command arrows (like the paper's Figs. 10-12), the minimum distance over time for several
safe distances (Figs. 11f-g, 12e-f), velocity commands against forces (Figs. 9-10), and an
animation."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from .closed_loop import TickRecord
from .world import Box, Cylinder, Prism

__all__ = ["animate", "distance_figure", "forces_figure", "trajectory_figure"]

_ROBOT, _USER, _AGENT, _STATIC = "#1f77b4", "#d62728", "#9467bd", "#7f7f7f"


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt: Any, fig: Any, path: Union[str, Path]) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def _draw_statics(ax: Any, statics: Sequence[Any]) -> None:
    from matplotlib.patches import Circle, Polygon

    for shape in statics:
        if isinstance(shape, Box):
            c, s = math.cos(shape.yaw), math.sin(shape.yaw)
            hl, hw = 0.5 * shape.size[0], 0.5 * shape.size[1]
            corners = [
                (shape.center[0] + c * u - s * v, shape.center[1] + s * u + c * v)
                for u, v in ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))
            ]
            ax.add_patch(Polygon(corners, closed=True, color=_STATIC, alpha=0.6, lw=0))
        elif isinstance(shape, Prism):
            ax.add_patch(Polygon(shape.vertices, closed=True, color=_STATIC, alpha=0.6, lw=0))
        elif isinstance(shape, Cylinder):
            ax.add_patch(Circle(shape.center, shape.radius, color=_STATIC, alpha=0.6, lw=0))


def _ellipse_patch(e: Sequence[float], **style: Any) -> Any:
    from matplotlib.patches import Ellipse

    return Ellipse((e[0], e[1]), 2 * e[2], 2 * e[3], angle=math.degrees(e[4]), **style)


def _world_arrow(pose: np.ndarray, v: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def trajectory_figure(
    records: List[TickRecord],
    statics: Sequence[Any],
    route: Optional[np.ndarray],
    path: Union[str, Path],
    title: str = "",
    snapshots: int = 6,
) -> Path:
    """Top-down view: statics, route, robot and user paths, the agents' paths, the predicted
    ellipses and the plan at a few instants, and the v_tgt (green) and command (blue) arrows."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(10, 6))
    _draw_statics(ax, statics)
    if route is not None:
        ax.plot(route[:, 0], route[:, 1], "--", color="k", lw=0.8, label="route")
    poses = np.array([r.pose for r in records])
    users = np.array([r.user for r in records])
    ax.plot(poses[:, 0], poses[:, 1], color=_ROBOT, lw=1.5, label="robot")
    ax.plot(users[:, 0], users[:, 1], color=_USER, lw=1.5, label="user")
    n_agents = max((r.agents.shape[0] for r in records), default=0)
    for k in range(n_agents):
        track = np.array([r.agents[k, :2] for r in records if r.agents.shape[0] > k])
        ax.plot(track[:, 0], track[:, 1], ":", color=_AGENT, lw=1.0)
    # snapshots where the planner saw obstacles, spread over the trial
    planned = [r for r in records if r.predicted is not None and len(r.predicted)]
    planned = planned or [r for r in records if r.predicted is not None]
    picks = planned[:: max(1, len(planned) // snapshots)] if planned else []
    for rec in picks:
        for obstacle in rec.predicted:
            ax.add_patch(_ellipse_patch(obstacle[0], fill=False, color="orange", lw=0.8))
            ax.add_patch(_ellipse_patch(obstacle[-1], fill=False, color="orange", lw=0.4, ls=":"))
        if rec.plan is not None:
            ax.plot(rec.plan[:, 0], rec.plan[:, 1], color="c", lw=0.8)
        ax.add_patch(plt.Circle(rec.user, 0.25, fill=False, color=_USER, lw=0.8))
        ax.add_patch(plt.Circle(rec.pose[:2], 0.3, fill=False, color=_ROBOT, lw=0.8))
        for agent in rec.agents:
            ax.add_patch(plt.Circle(agent[:2], agent[2], fill=False, color=_AGENT, lw=0.8))
        for vec, color in ((rec.status.v_tgt, "g"), (rec.command, "b")):
            d = _world_arrow(rec.pose, vec)
            ax.arrow(rec.pose[0], rec.pose[1], 2 * d[0], 2 * d[1], color=color, width=0.02)
    # the robot's surroundings, not wherever the agents walk off to
    both = np.vstack([poses[:, :2], users])
    ax.set_xlim(both[:, 0].min() - 4.0, both[:, 0].max() + 4.0)
    ax.set_ylim(both[:, 1].min() - 4.0, both[:, 1].max() + 4.0)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    return _save(plt, fig, path)


def distance_figure(
    runs: Dict[str, List[TickRecord]], path: Union[str, Path], title: str = ""
) -> Path:
    """Minimum distance of the robot and of the user to any obstacle over time, one line per
    run (e.g. one per safe distance)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for label, records in runs.items():
        t = [r.t for r in records]
        axes[0].plot(t, [r.robot_clearance for r in records], label=label)
        axes[1].plot(t, [r.user_clearance for r in records], label=label)
    for ax, who in zip(axes, ("robot", "user")):
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel("t (s)")
        ax.set_title(f"{who}: clearance to the nearest obstacle")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("m (surface to surface)")
    axes[0].set_ylim(-0.5, 3.0)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(plt, fig, path)


def forces_figure(records: List[TickRecord], path: Union[str, Path], title: str = "") -> Path:
    """Velocity commands and v_tgt against the estimated and true user wrench."""
    plt = _plt()
    t = np.array([r.t for r in records])
    cmd = np.array([r.command for r in records])
    tgt = np.array([r.status.v_tgt for r in records])
    est = np.array([r.status.wrench for r in records])[:, [0, 1, 5]]
    true = np.array([r.wrench for r in records])[:, [0, 1, 5]]
    fig, axes = plt.subplots(3, 2, figsize=(11, 7), sharex=True)
    names = (("vx (m/s)", "Fx (N)"), ("vy (m/s)", "Fy (N)"), ("wz (rad/s)", "Mz (N m)"))
    for i, (vel, force) in enumerate(names):
        axes[i, 0].plot(t, cmd[:, i], label="command")
        axes[i, 0].plot(t, tgt[:, i], label="v_tgt", alpha=0.8)
        axes[i, 0].set_ylabel(vel)
        axes[i, 1].plot(t, est[:, i], label="estimated")
        axes[i, 1].plot(t, true[:, i], label="true", alpha=0.8)
        axes[i, 1].set_ylabel(force)
    axes[0, 0].legend(fontsize=8)
    axes[0, 1].legend(fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(plt, fig, path)


def animate(
    records: List[TickRecord],
    statics: Sequence[Any],
    route: Optional[np.ndarray],
    path: Union[str, Path],
    every: int = 5,
) -> Path:
    """A GIF (or MP4 when the name ends in .mp4 and ffmpeg is installed) of the trial."""
    plt = _plt()
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(8, 5))
    poses = np.array([r.pose for r in records])
    users = np.array([r.user for r in records])
    frames = list(range(0, len(records), every))

    def draw(i: int) -> None:
        ax.clear()
        _draw_statics(ax, statics)
        if route is not None:
            ax.plot(route[:, 0], route[:, 1], "--", color="k", lw=0.8)
        ax.plot(poses[: i + 1, 0], poses[: i + 1, 1], color=_ROBOT)
        ax.plot(users[: i + 1, 0], users[: i + 1, 1], color=_USER)
        rec = records[i]
        ax.add_patch(plt.Circle(rec.pose[:2], 0.3, color=_ROBOT, alpha=0.5))
        ax.add_patch(plt.Circle(rec.user, 0.25, color=_USER, alpha=0.5))
        for agent in rec.agents:
            ax.add_patch(plt.Circle(agent[:2], agent[2], color=_AGENT, alpha=0.5))
        ax.set_xlim(poses[:, 0].min() - 3, poses[:, 0].max() + 3)
        ax.set_ylim(poses[:, 1].min() - 3, poses[:, 1].max() + 3)
        ax.set_aspect("equal")
        ax.set_title(f"t = {rec.t:.1f} s")

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    animation = FuncAnimation(fig, draw, frames=frames)
    writer = FFMpegWriter(fps=10) if out.suffix == ".mp4" else PillowWriter(fps=10)
    animation.save(str(out), writer=writer)
    plt.close(fig)
    return out
