"""`hexguide run tracking-scenes`: the tracker on synthetic scenes with known ground truth, over
many seeds, so the bounds the tests check on a few seeds can be read as rates.

Every scene: 10 Hz frames, 2 cm centre noise, 2 cm axis noise, 0.05 rad orientation noise, 10 %
missed detections, Poisson clutter (1 small ellipse per frame over 12 m x 12 m).
"""

from __future__ import annotations

import argparse
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

from ..bench._timing import add_output_arguments, emit, markdown_table
from ..sim.detections import FRAME_PERIOD, line, scene, turn_then_stop
from ..tracking import ObstacleTracker, TrackerConfig, TrackStatus

NAME = "tracking-scenes"
HELP = "tracker on synthetic scenes with ground truth, rates of each bound over many seeds"

DT = FRAME_PERIOD


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, default=100, help="runs per scene")
    parser.add_argument("--first-seed", type=int, default=1000)
    add_output_arguments(parser)


def _nearest(tracker: ObstacleTracker, p: np.ndarray) -> Optional[Tuple[int, np.ndarray]]:
    tracks = tracker.tracks()
    confirmed = tracks.status != TrackStatus.TENTATIVE
    if not confirmed.any():
        return None
    d = np.hypot(*(tracks.states[:, :2] - p).T)
    d[~confirmed] = np.inf
    i = int(np.argmin(d))
    return (int(tracks.ids[i]), tracks.states[i]) if d[i] <= 0.4 else None


def _ids(objects, frames, tracker) -> List[List[int]]:
    history: List[List[int]] = [[] for _ in objects]
    for t, rows, _ in frames:
        tracker.update(t, rows)
        for j, (trajectory, _) in enumerate(objects):
            found = _nearest(tracker, trajectory(t))
            if found is not None:
                history[j].append(found[0])
    return history


def _pedestrian(seed: int, config: TrackerConfig) -> Dict[str, float]:
    heading = np.array([1.0, 0.3]) / np.hypot(1.0, 0.3)
    walk = line((-4.0, -1.0), 1.5 * heading)
    frames = scene([(walk, (0.3, 0.25, 0.2))], seed, 6.0)
    first = next(k for k, f in enumerate(frames) if f[2][0])
    tracker = ObstacleTracker(config)
    velocity_error, worst = np.inf, 0.0
    for k, (t, rows, _) in enumerate(frames):
        tracker.update(t, rows)
        found = _nearest(tracker, walk(t))
        if k == first + 10 and found is not None:
            velocity_error = float(np.hypot(*(found[1][2:4] - 1.5 * heading)))
        if k >= first + 10 and t + 1.0 <= frames[-1][0] + 1e-9:
            if found is None:
                worst = np.inf
                continue
            ids, pred = tracker.predict(10, DT)
            row = int(np.flatnonzero(ids == found[0])[0])
            worst = max(worst, float(np.hypot(*(pred[row, 10, :2] - walk(t + 1.0)))))
    return {"velocity error at 1 s (m/s)": velocity_error, "worst 1-s prediction error (m)": worst}


def _static(seed: int, config: TrackerConfig) -> Dict[str, float]:
    box = line((2.0, 1.0), (0.0, 0.0))
    frames = scene([(box, (0.4, 0.25, 0.5))], seed, 6.0)
    first = next(k for k, f in enumerate(frames) if f[2][0])
    tracker = ObstacleTracker(config)
    speed, drift = 0.0, 0.0
    for k, (t, rows, _) in enumerate(frames):
        tracker.update(t, rows)
        if k >= first + 10:
            found = _nearest(tracker, box(t))
            if found is None:
                return {"worst speed after 1 s (m/s)": np.inf, "worst 2-s drift (m)": np.inf}
            speed = max(speed, float(np.hypot(*found[1][2:4])))
            ids, pred = tracker.predict(20, DT)
            row = int(np.flatnonzero(ids == found[0])[0])
            drift = max(drift, float(np.hypot(*(pred[row, :, :2] - box(t)).T).max()))
    return {"worst speed after 1 s (m/s)": speed, "worst 2-s drift (m)": drift}


def _switches(objects, seed: int, duration: float, config: TrackerConfig) -> Dict[str, float]:
    frames = scene(objects, seed, duration)
    history = _ids(objects, frames, ObstacleTracker(config))
    switches = sum(sum(1 for u, v in zip(h, h[1:]) if u != v) for h in history)
    untracked = 1.0 - min(len(h) for h in history) / len(frames)
    return {"id switches": float(switches), "frames without a confirmed track": untracked}


def _crossing(layout: str) -> Callable[[int, TrackerConfig], Dict[str, float]]:
    v = 1.5
    if layout == "perpendicular":
        lag = 0.8 * np.sqrt(2.0) / v
        a, b = line((-4.0, 0.0), (v, 0.0)), line((0.0, -4.0 - v * lag), (0.0, v))
    else:
        a, b = line((-4.0, 0.4), (v, 0.0)), line((4.0, -0.4), (-v, 0.0))
    objects = [(a, (0.3, 0.22, 0.0)), (b, (0.3, 0.22, np.pi / 2))]
    return lambda seed, config: _switches(objects, seed, 6.0, config)


def _running(seed: int, config: TrackerConfig) -> Dict[str, float]:
    v = 3.0
    objects = [
        (line((-6.0, -2.0), (v, 0.0)), (0.3, 0.25, 0.0)),
        (line((-2.0, 5.0), (0.0, -v)), (0.3, 0.22, 1.2)),
        (line((5.0, 4.0), (-v / np.sqrt(2), -v / np.sqrt(2))), (0.28, 0.24, -0.4)),
    ]
    return _switches(objects, seed, 3.5, config)


def _turning(seed: int, config: TrackerConfig) -> Dict[str, float]:
    return _switches([(turn_then_stop, (0.3, 0.25, 0.0))], seed, 7.0, config)


_ID_BOUNDS = {"id switches": 0.5, "frames without a confirmed track": 0.2}

# scene -> (run, {metric: bound}); a run passes when every metric is below its bound.
SCENES: Dict[str, Tuple[Callable[[int, TrackerConfig], Dict[str, float]], Dict[str, float]]] = {
    "pedestrian 1.5 m/s": (
        _pedestrian,
        {"velocity error at 1 s (m/s)": 0.15, "worst 1-s prediction error (m)": 0.2},
    ),
    "static box": (_static, {"worst speed after 1 s (m/s)": 0.05, "worst 2-s drift (m)": 0.15}),
    "crossing, perpendicular": (_crossing("perpendicular"), _ID_BOUNDS),
    "crossing, oncoming": (_crossing("oncoming"), _ID_BOUNDS),
    "3 runners at 3 m/s": (_running, _ID_BOUNDS),
    "turn (2.25 m/s^2) and stop": (_turning, _ID_BOUNDS),
}


def run(args: argparse.Namespace) -> int:
    if args.seeds < 1:
        raise ValueError("--seeds must be >= 1")
    config = TrackerConfig()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    results: Dict[str, Any] = {"experiment": NAME, "seeds": list(seeds), "scenes": {}}
    rows = []
    for name, (runner, bounds) in SCENES.items():
        samples = [runner(seed, config) for seed in seeds]
        failed = [s for s, m in zip(seeds, samples) if any(m[k] >= b for k, b in bounds.items())]
        entry: Dict[str, Any] = {"runs": len(samples), "failed_seeds": failed, "metrics": {}}
        for metric in samples[0]:
            values = np.array([m[metric] for m in samples])
            stats = {
                "median": float(np.median(values)),
                "p95": float(np.percentile(values, 95)),
                "max": float(values.max()),
                "bound": bounds.get(metric),
            }
            entry["metrics"][metric] = stats
            bound = "" if metric not in bounds else f"< {bounds[metric]:g}"
            rows.append([name, metric, bound, stats["median"], stats["p95"], stats["max"]])
        rows.append([name, "runs failing a bound", "", "", "", f"{len(failed)}/{len(samples)}"])
        results["scenes"][name] = entry
    table = markdown_table(["scene", "metric", "bound", "median", "p95", "max"], rows)
    emit(results, table, args.json)
    return 0
