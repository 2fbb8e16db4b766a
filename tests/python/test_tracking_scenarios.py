"""Synthetic scenes with known ground truth: 2 cm centre noise, shape noise, 10 % missed
detections and clutter, several seeds each so the bounds are not luck."""

from __future__ import annotations

from typing import Dict, List

import numpy as np
import pytest

from hexguide import ObstacleTracker, TrackStatus
from hexguide.sim.detections import line, scene, turn_then_stop

DT = 0.1
SEEDS = range(8)


def nearest_track(tracker: ObstacleTracker, position: np.ndarray, confirmed: bool, radius=0.4):
    tracks = tracker.tracks()
    mask = tracks.status != TrackStatus.TENTATIVE if confirmed else np.ones(len(tracks.ids), bool)
    if not mask.any():
        return None
    d = np.hypot(*(tracks.states[:, :2] - position).T)
    d[~mask] = np.inf
    i = int(np.argmin(d))
    return (int(tracks.ids[i]), tracks.states[i]) if d[i] <= radius else None


def id_history(objects, frames, tracker) -> Dict[int, List[int]]:
    """Per object, the id of the confirmed track on it in each frame where there is one."""
    history: Dict[int, List[int]] = {j: [] for j in range(len(objects))}
    for t, ellipses, _ in frames:
        tracker.update(t, ellipses)
        for j, (trajectory, _) in enumerate(objects):
            found = nearest_track(tracker, trajectory(t), confirmed=True)
            if found is not None:
                history[j].append(found[0])
    return history


def switches(ids: List[int]) -> int:
    return sum(1 for u, v in zip(ids, ids[1:]) if u != v)


@pytest.mark.parametrize("seed", SEEDS)
def test_pedestrian_velocity_and_one_second_prediction(seed):
    speed = 1.5
    heading = np.array([1.0, 0.3]) / np.hypot(1.0, 0.3)
    walk = line((-4.0, -1.0), tuple(speed * heading))
    objects = [(walk, (0.3, 0.25, 0.2))]
    frames = scene(objects, seed)
    first = next(k for k, f in enumerate(frames) if f[2][0])
    tracker = ObstacleTracker()
    worst_prediction = 0.0
    for k, (t, ellipses, _) in enumerate(frames):
        tracker.update(t, ellipses)
        if k == first + 10:  # one second after first sight
            found = nearest_track(tracker, walk(t), confirmed=True)
            assert found is not None, "no confirmed track on the pedestrian after 1 s"
            velocity_error = np.hypot(*(found[1][2:4] - speed * heading))
            assert velocity_error < 0.15, velocity_error
        if first + 10 <= k and t + 1.0 <= frames[-1][0] + 1e-9:
            ids, predicted = tracker.predict(10, DT)
            found = nearest_track(tracker, walk(t), confirmed=True)
            assert found is not None
            row = int(np.flatnonzero(ids == found[0])[0])
            error = np.hypot(*(predicted[row, 10, :2] - walk(t + 1.0)))
            worst_prediction = max(worst_prediction, error)
    assert worst_prediction < 0.2, worst_prediction


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("layout", ["perpendicular", "oncoming"])
def test_crossing_pedestrians_keep_their_ids(seed, layout):
    v = 1.5
    if layout == "perpendicular":
        # B reaches the crossing point `lag` s after A; they are closest half-way, v lag / sqrt(2)
        # apart.
        lag = 0.8 * np.sqrt(2.0) / v
        a = line((-4.0, 0.0), (v, 0.0))
        b = line((0.0, -4.0 - v * lag), (0.0, v))
        t_close = 4.0 / v + lag / 2
    else:
        a = line((-4.0, 0.4), (v, 0.0))
        b = line((4.0, -0.4), (-v, 0.0))
        t_close = 4.0 / v
    closest = np.hypot(*(a(t_close) - b(t_close)))
    assert closest == pytest.approx(0.8, abs=1e-6)
    objects = [(a, (0.3, 0.22, 0.0)), (b, (0.3, 0.22, np.pi / 2))]
    frames = scene(objects, seed)
    history = id_history(objects, frames, ObstacleTracker())
    for j in range(2):
        assert len(history[j]) >= 0.8 * len(frames), "object not tracked most of the time"
        assert switches(history[j]) == 0, history[j]
    assert set(history[0]).isdisjoint(history[1])


@pytest.mark.parametrize("seed", SEEDS)
def test_static_box_stays_still(seed):
    box = line((2.0, 1.0), (0.0, 0.0))
    objects = [(box, (0.4, 0.25, 0.5))]
    frames = scene(objects, seed)
    first = next(k for k, f in enumerate(frames) if f[2][0])
    tracker = ObstacleTracker()
    for k, (t, ellipses, _) in enumerate(frames):
        tracker.update(t, ellipses)
        if k >= first + 10:
            found = nearest_track(tracker, box(t), confirmed=True)
            assert found is not None
            speed = np.hypot(*found[1][2:4])
            assert speed < 0.05, (t, speed)
            ids, predicted = tracker.predict(20, DT)
            row = int(np.flatnonzero(ids == found[0])[0])
            drift = np.hypot(*(predicted[row, :, :2] - box(t)).T).max()
            assert drift < 0.15, (t, drift)


@pytest.mark.parametrize("seed", SEEDS)
def test_running_pedestrians_keep_one_id_each(seed):
    v = 3.0
    objects = [
        (line((-6.0, -2.0), (v, 0.0)), (0.3, 0.25, 0.0)),
        (line((-2.0, 5.0), (0.0, -v)), (0.3, 0.22, 1.2)),
        (line((5.0, 4.0), (-v / np.sqrt(2), -v / np.sqrt(2))), (0.28, 0.24, -0.4)),
    ]
    frames = scene(objects, seed, duration=3.5)
    history = id_history(objects, frames, ObstacleTracker())
    for j in range(len(objects)):
        assert len(history[j]) >= 0.8 * len(frames)
        assert len(set(history[j])) == 1, history[j]


@pytest.mark.parametrize("seed", SEEDS)
def test_turning_and_stopping_pedestrian_keeps_its_id(seed):
    objects = [(turn_then_stop, (0.3, 0.25, 0.0))]
    frames = scene(objects, seed, duration=7.0)
    tracker = ObstacleTracker()
    history = id_history(objects, frames, tracker)
    assert len(history[0]) >= 0.8 * len(frames)
    assert len(set(history[0])) == 1, history[0]
    found = nearest_track(tracker, turn_then_stop(7.0), confirmed=True)
    assert found is not None and np.hypot(*found[1][2:4]) < 0.1  # stopped for 2 s


def test_dropped_frames_use_the_real_time_step():
    walk = line((0.0, 0.0), (1.5, 0.0))
    tracker = ObstacleTracker()
    times = [k * DT for k in range(15)] + [1.9, 2.0, 2.1]  # 0.5 s without frames
    for t in times:
        tracker.update(t, [[*walk(t), 0.3, 0.2, 0.0]])
    tracks = tracker.tracks()
    assert len(tracks.ids) == 1 and tracks.status[0] == TrackStatus.CONFIRMED
    assert tracks.states[0, 2] == pytest.approx(1.5, abs=0.05)
