"""Synthetic detection sequences for the tracker: ground-truth trajectories seen as noisy ellipse
frames, with missed detections and clutter, as the perception stage would report them."""

from __future__ import annotations

from typing import Callable, List, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

Trajectory = Callable[[float], NDArray[np.float64]]
Frame = Tuple[float, NDArray[np.float64], List[bool]]

FRAME_PERIOD = 0.1  # the LiDAR's 10 Hz


def line(start: Sequence[float], velocity: Sequence[float]) -> Trajectory:
    """Constant velocity from `start` at t = 0."""
    p0, v = np.asarray(start, float), np.asarray(velocity, float)
    return lambda t: p0 + v * t


def turn_then_stop(t: float) -> NDArray[np.float64]:
    """1.5 m/s east for 2 s, a quarter circle of radius 1 m (2.25 m/s^2), north for 1.5 s, then a
    stop within 0.5 s (3 m/s^2)."""
    v, r = 1.5, 1.0
    t_arc = np.pi / 2 * r / v
    if t < 2.0:
        return np.array([-3.0 + v * t, 0.0])
    if t < 2.0 + t_arc:
        phi = v * (t - 2.0) / r
        return np.array([r * np.sin(phi), r * (1 - np.cos(phi))])
    t3 = t - 2.0 - t_arc
    if t3 < 1.5:
        return np.array([r, r + v * t3])
    t4 = min(t3 - 1.5, 0.5)
    return np.array([r, r + v * 1.5 + v * t4 - v * t4 * t4])


def normalise(ellipse: NDArray[np.float64]) -> NDArray[np.float64]:
    """The ellipse contract of docs/design.md: a >= b, theta in (-pi/2, pi/2]."""
    cx, cy, a, b, th = ellipse
    if a < b:
        a, b, th = b, a, th + np.pi / 2
    th = (th + np.pi / 2) % np.pi - np.pi / 2
    if th <= -np.pi / 2:
        th += np.pi
    return np.array([cx, cy, a, b, th])


def scene(
    objects: Sequence[Tuple[Trajectory, Tuple[float, float, float]]],
    seed: int,
    duration: float = 6.0,
    clutter_rate: float = 1.0,
    miss_rate: float = 0.1,
) -> List[Frame]:
    """Frames (t, ellipses (m, 5), detected flag per object) at 10 Hz, rows shuffled.

    Each object is (trajectory, (a, b, theta)); a detection has 2 cm centre noise, 2 cm axis noise
    and 0.05 rad orientation noise; clutter is Poisson(`clutter_rate`) small ellipses a frame
    anywhere within 6 m."""
    rng = np.random.default_rng(seed)
    frames = []
    for k in range(round(duration / FRAME_PERIOD) + 1):
        t = k * FRAME_PERIOD
        rows, seen = [], []
        for trajectory, (a, b, th) in objects:
            hit = bool(rng.random() >= miss_rate)
            seen.append(hit)
            if hit:
                c = trajectory(t) + rng.normal(0.0, 0.02, 2)
                shape = [max(a + rng.normal(0, 0.02), 0.02), max(b + rng.normal(0, 0.02), 0.02)]
                rows.append(normalise(np.array([*c, *shape, th + rng.normal(0, 0.05)])))
        for _ in range(rng.poisson(clutter_rate)):
            clutter = [
                *rng.uniform(-6, 6, 2),
                *rng.uniform(0.05, 0.2, 2),
                rng.uniform(-np.pi, np.pi),
            ]
            rows.append(normalise(np.array(clutter)))
        order = rng.permutation(len(rows))
        frames.append((t, np.array(rows).reshape(-1, 5)[order], seen))
    return frames
