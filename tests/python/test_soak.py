"""Soak: the GuideController at 50 Hz in the closed-loop simulator for a long simulated time.

The robot walks laps of a 10 m square route past posts while pedestrians cross the far side of
the square every 15 s, so tracks are born and die all along. Checked: resident memory flat
(< 5 % growth from the end of the warm-up to the end), the per-tick p99 of the controller's CPU
time within 10 % between the first and the last window (the wall-time p99 is reported too),
track ids far from any overflow, no NaN and every command within the limits.

In the suite it runs 90 simulated seconds (windows of 20 s). The hour of the hardening issue:

    PYTHONPATH=python python tests/python/test_soak.py --seconds 3600 --window 600

whose figures are in docs/reliability.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from typing import Any, Dict

import numpy as np

import hexguide
from hexguide.sim.closed_loop import ClosedLoop
from hexguide.sim.world import Cylinder, Pedestrian, World

SIDE = 10.0
SPAWN_EVERY = 15.0


def _rss_bytes() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _route(laps: int) -> hexguide.Route:
    square = [[0.0, 0.0], [SIDE, 0.0], [SIDE, SIDE], [0.0, SIDE]]
    return hexguide.Route([*(square * laps), [0.0, 0.0]])


def _statics() -> tuple:
    return (
        Cylinder((SIDE / 2, 1.4), 0.2, 1.2),
        Cylinder((SIDE - 1.4, SIDE / 2), 0.2, 1.2),
        Cylinder((SIDE / 2, SIDE - 1.4), 0.2, 1.2),
    )


def _walkers(t: float, pose: np.ndarray) -> tuple:
    """Two pedestrians crossing the side of the square opposite the robot, from now on."""
    centre = np.array([SIDE / 2, SIDE / 2])
    far = centre - (pose[:2] - centre)  # the point of the square opposite the robot
    people = []
    for offset, speed in ((-1.0, 1.0), (1.0, -1.2)):
        start = far + np.array([offset * 6.0, offset * 0.5])
        velocity = np.array([speed, 0.0])
        people.append(Pedestrian(tuple(start - velocity * t), tuple(velocity)))
    return tuple(people)


class _TimedController:
    """The controller with the CPU time of each `step` of the calling thread recorded: on a
    shared machine that is the controller's own cost, where wall time adds the waits for a
    core."""

    def __init__(self, controller: hexguide.GuideController) -> None:
        self.controller = controller
        self.cpu = 0.0

    def step(self, *args: Any, **kwargs: Any) -> Any:
        started = time.thread_time()
        out = self.controller.step(*args, **kwargs)
        self.cpu = time.thread_time() - started
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self.controller, name)


def soak(seconds: float, window: float) -> Dict[str, Any]:
    config = hexguide.GuideConfig.from_mapping({"mpc": {"osqp_time_limit": 0.0}})
    laps = max(1, math.ceil(seconds * config.route.speed / (4 * SIDE)) + 1)
    controller = hexguide.GuideController(config, route=_route(laps))
    timed = _TimedController(controller)
    loop = ClosedLoop(World(statics=_statics()), timed, seed=5)  # type: ignore[arg-type]
    limit = np.array([config.robot.v_max, config.robot.v_max, config.robot.w_max])
    ticks = round(seconds / loop.tick)
    per_window = round(window / loop.tick)
    first, last = [], []
    first_cpu, last_cpu = [], []
    rss_warm = 0
    max_id = -1
    non_finite = 0
    over_limit = 0
    next_spawn = 0.0
    path = 0.0
    previous = loop.robot.pose[:2].copy()
    for k in range(ticks):
        if loop.t >= next_spawn:
            loop.world = World(statics=_statics(), pedestrians=_walkers(loop.t, loop.robot.pose))
            next_spawn += SPAWN_EVERY
        record = loop.step()
        loop.records.clear()  # the harness keeps nothing per tick: only the controller grows
        path += float(np.hypot(*(loop.robot.pose[:2] - previous)))
        previous = loop.robot.pose[:2].copy()
        status = record.status
        if k < per_window:
            first.append(status.timings["total"])
            first_cpu.append(timed.cpu)
        elif k >= ticks - per_window:
            last.append(status.timings["total"])
            last_cpu.append(timed.cpu)
        if k == per_window:
            rss_warm = _rss_bytes()
        non_finite += int(not np.isfinite(record.command).all())
        over_limit += int(bool((np.abs(record.command) > limit + 1e-12).any()))
        ids = controller.tracker.predict(1, 0.1)[0] if k % 50 == 0 else ()
        if len(ids):
            max_id = max(max_id, int(np.max(ids)))
    rss_end = _rss_bytes()
    status = controller.tracker.status
    return {
        "simulated_s": seconds,
        "ticks": ticks,
        "window_s": window,
        "rss_warm_mb": rss_warm / 2**20,
        "rss_end_mb": rss_end / 2**20,
        "rss_growth": rss_end / rss_warm - 1.0,
        "p99_first_ms": float(np.percentile(first, 99)) * 1e3,
        "p99_last_ms": float(np.percentile(last, 99)) * 1e3,
        "p99_ratio": float(np.percentile(last, 99) / np.percentile(first, 99)),
        "cpu_p99_first_ms": float(np.percentile(first_cpu, 99)) * 1e3,
        "cpu_p99_last_ms": float(np.percentile(last_cpu, 99)) * 1e3,
        "cpu_p99_ratio": float(np.percentile(last_cpu, 99) / np.percentile(first_cpu, 99)),
        "median_ms": float(np.median(first + last)) * 1e3,
        "tracks_born": status.tracks_born,
        "max_track_id": max_id,
        "non_finite_commands": non_finite,
        "commands_over_limit": over_limit,
        "path_m": path,
    }


def test_soak_short():
    result = soak(90.0, 20.0)
    assert result["non_finite_commands"] == 0 and result["commands_over_limit"] == 0
    assert result["rss_growth"] < 0.05, result
    # on the controller's CPU time, which the machine's other work disturbs least; a generous
    # bound for the short run, the 10 % for the hour (docs/reliability.md)
    assert result["cpu_p99_ratio"] < 1.5, result
    assert result["tracks_born"] >= 6  # pedestrians were tracked all along
    assert result["path_m"] > 0.5 * 90.0 * 0.4  # it walked its laps, at most 0.4 m/s
    assert 0 <= result["max_track_id"] < 2**31


def main(argv: Any = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3600.0)
    parser.add_argument("--window", type=float, default=600.0)
    args = parser.parse_args(argv)
    result = soak(args.seconds, args.window)
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")
    ok = (
        result["rss_growth"] < 0.05
        and result["cpu_p99_ratio"] < 1.10
        and result["non_finite_commands"] == 0
        and result["commands_over_limit"] == 0
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
