"""`hexguide bench tracking`: one frame of the tracking stage, update + predict over the MPC
horizon, with 20 tracked pedestrians.

The peer, measured in the same run, is a straightforward per-track implementation in numpy of
the same association and of a single 9-state constant-acceleration Kalman filter (eq. 32,
textbook update), the way the tracking stage would be written without the batched C++ track set.
"""

from __future__ import annotations

import argparse
from typing import Any, Dict, List

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..tracking import ObstacleTracker, TrackerConfig
from ._timing import add_output_arguments, emit, markdown_table, measure

NAME = "tracking"
HELP = "obstacle tracking: update + predict(20 steps) with 20 tracks, against a numpy peer"

TARGET_US = 200.0
DT = 0.1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tracks", type=int, default=20, help="pedestrians in the scene")
    parser.add_argument("--steps", type=int, default=20, help="prediction horizon Z")
    parser.add_argument("--repeat", type=int, default=500, help="timed frames of hexguide")
    parser.add_argument("--seed", type=int, default=0)
    add_output_arguments(parser)


def make_frames(tracks: int, frames: int, seed: int) -> List[np.ndarray]:
    """Pedestrians at 0.5-3 m/s on straight lines, 2 cm centre noise, shuffled rows."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(-10.0, 10.0, (tracks, 2))
    heading = rng.uniform(-np.pi, np.pi, tracks)
    speed = rng.uniform(0.5, 3.0, tracks)
    velocity = speed[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    shape = np.column_stack(
        [
            rng.uniform(0.25, 0.35, tracks),
            rng.uniform(0.15, 0.25, tracks),
            rng.uniform(-1.5, 1.5, tracks),
        ]
    )
    out = []
    for k in range(frames):
        centres = start + velocity * k * DT + rng.normal(0.0, 0.02, (tracks, 2))
        rows = np.column_stack([centres, shape + rng.normal(0.0, 0.01, (tracks, 3))])
        out.append(np.ascontiguousarray(rows[rng.permutation(tracks)]))
    return out


class NumpyPeer:
    """Per-track numpy Kalman filters with the same Hungarian association."""

    def __init__(self, d_max: float = 1.0) -> None:
        self.d_max = d_max
        self.x: List[np.ndarray] = []
        self.P: List[np.ndarray] = []
        self.t = None
        self.H = np.zeros((5, 9))
        self.H[range(5), [0, 1, 6, 7, 8]] = 1.0
        self.R = np.diag([0.05**2, 0.05**2, 0.05**2, 0.05**2, 0.15**2])

    @staticmethod
    def transition(T: float) -> np.ndarray:
        A = np.eye(9)
        A[0, 2] = A[1, 3] = A[2, 4] = A[3, 5] = T
        A[0, 4] = A[1, 5] = T * T / 2
        return A

    @staticmethod
    def noise(T: float) -> np.ndarray:
        Q = np.zeros((9, 9))
        block = 1.0 * np.array(
            [
                [T**5 / 20, T**4 / 8, T**3 / 6],
                [T**4 / 8, T**3 / 3, T**2 / 2],
                [T**3 / 6, T**2 / 2, T],
            ]
        )
        for i in range(2):
            idx = [i, 2 + i, 4 + i]
            Q[np.ix_(idx, idx)] = block
        Q[6, 6] = Q[7, 7] = 1e-3 * T
        Q[8, 8] = 2.5e-2 * T
        return Q

    def update(self, t: float, ellipses: np.ndarray) -> None:
        if self.t is not None:
            A, Q = self.transition(t - self.t), self.noise(t - self.t)
            for i in range(len(self.x)):
                self.x[i] = A @ self.x[i]
                self.P[i] = A @ self.P[i] @ A.T + Q
        self.t = t
        matched = set()
        if self.x:
            centres = np.array([x[:2] for x in self.x])
            cost = np.linalg.norm(centres[:, None, :] - ellipses[None, :, :2], axis=2)
            rows, cols = linear_sum_assignment(np.where(cost <= self.d_max, cost, 1e9))
            for r, c in zip(rows, cols):
                if cost[r, c] > self.d_max:
                    continue
                x, P = self.x[r], self.P[r]
                S = self.H @ P @ self.H.T + self.R
                K = P @ self.H.T @ np.linalg.inv(S)
                self.x[r] = x + K @ (ellipses[c] - self.H @ x)
                IKH = np.eye(9) - K @ self.H
                self.P[r] = IKH @ P @ IKH.T + K @ self.R @ K.T
                matched.add(int(c))
        for c in range(ellipses.shape[0]):
            if c not in matched:
                x = np.zeros(9)
                x[[0, 1, 6, 7, 8]] = ellipses[c]
                self.x.append(x)
                self.P.append(np.diag([0.0025, 0.0025, 2.25, 2.25, 1.0, 1.0, 0.0025, 0.0025, 0.1]))

    def predict(self, steps: int, dt: float, inflate: float) -> np.ndarray:
        A, Q = self.transition(dt), self.noise(dt)
        out = np.empty((len(self.x), steps + 1, 5))
        for i, (x, P) in enumerate(zip(self.x, self.P)):
            for k in range(steps + 1):
                grow = inflate * np.sqrt(np.linalg.eigvalsh(P[:2, :2])[-1])
                out[i, k] = [x[0], x[1], x[6] + grow, x[7] + grow, x[8]]
                x, P = A @ x, A @ P @ A.T + Q
        return out


def run(args: argparse.Namespace) -> int:
    if args.tracks < 1 or args.steps < 0 or args.repeat < 1:
        raise ValueError("--tracks and --repeat must be >= 1 and --steps >= 0")
    warm = 30
    peer_repeat = max(20, args.repeat // 10)
    frames = make_frames(args.tracks, warm + args.repeat + 10 + peer_repeat + 10, args.seed)
    inflate = 2.0

    tracker = ObstacleTracker(TrackerConfig())
    peer = NumpyPeer()
    for k in range(warm):
        tracker.update(k * DT, frames[k])
        peer.update(k * DT, frames[k])
    state = {"hexguide": warm, "peer": warm}

    def hexguide_frame() -> Any:
        k = state["hexguide"]
        state["hexguide"] = k + 1
        tracker.update(k * DT, frames[k])
        return tracker.predict(args.steps, DT, inflate_sigmas=inflate)

    def peer_frame() -> Any:
        k = state["peer"]
        state["peer"] = k + 1
        peer.update(k * DT, frames[k])
        return peer.predict(args.steps, DT, inflate)

    ours = measure(hexguide_frame, repeat=args.repeat, warmup=5)
    theirs = measure(peer_frame, repeat=peer_repeat, warmup=5)
    ids, _ = tracker.predict(args.steps, DT)
    ratio = theirs.median / ours.median
    results: Dict[str, Any] = {
        "benchmark": NAME,
        "tracks": args.tracks,
        "steps": args.steps,
        "inflate_sigmas": inflate,
        "reported_tracks": int(ids.size),
        "hexguide": ours.to_dict(),
        "numpy_per_track": theirs.to_dict(),
        "speedup": ratio,
        "target_median_us": TARGET_US,
        "meets_target": ours.median * 1e6 <= TARGET_US,
    }
    table = markdown_table(
        ["implementation", "median (us)", "p99 (us)", "samples", "speed-up"],
        [
            ["hexguide.ObstacleTracker", ours.median * 1e6, ours.p99 * 1e6, ours.samples, ratio],
            [
                "numpy per-track KF (peer)",
                theirs.median * 1e6,
                theirs.p99 * 1e6,
                theirs.samples,
                1.0,
            ],
        ],
    )
    table += (
        f"\n\nupdate + predict({args.steps}) with {args.tracks} tracks ({ids.size} confirmed), "
        f"target median <= {TARGET_US:.0f} us: {'met' if results['meets_target'] else 'NOT met'}"
    )
    emit(results, table, args.json)
    return 0
