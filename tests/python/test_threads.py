"""Perception in its own thread while the FC-MPC ticks in the main thread (docs/threads.md).

Each stage object is used by one thread only. The perception thread's results must equal those
of a fresh `Perception` fed the same frames in one thread, the planner's solutions those of a
fresh `FCMPC` fed the same inputs, and the two must really have run at the same time: at least
one MPC cycle starts and ends inside one perception call, which needs the perception kernels to
release the GIL.

The interpreter's switch interval is raised to 1 s for the concurrent part. Python then never
takes the GIL from a thread that is running bytecode within the ~1 ms calls measured here, so an
MPC cycle can run inside a perception call only while perception has released the GIL itself.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import List, Tuple

import numpy as np

import hexguide
from hexguide.sim import clustering_scene
from hexguide.sim.lidar import Lidar

FRAMES = 30
RESOLUTION = 0.05
MIN_CYCLES = 5  # the planner runs at least this often, even after perception has finished
MAX_CYCLES = 5000  # and stops here even if the perception thread hangs

STATE = (0.0, 0.0, 0.0)
V_TGT = (0.3, 0.0, 0.0)
# A straight route along x at the commanded speed (0.03 m per 0.1 s step), k = 0..Z.
REFERENCE = np.column_stack([0.03 * np.arange(21), np.zeros(21), np.zeros(21)])
# Static obstacles (cx, cy, a, b, theta) near the route.
OBSTACLES = np.array(
    [
        [2.0, 0.6, 0.3, 0.2, 0.0],
        [3.0, -0.9, 0.6, 0.2, 0.4],
        [1.5, 1.4, 0.25, 0.25, 0.0],
    ]
)

Frame = Tuple[np.ndarray, Tuple[float, float, float]]
Interval = Tuple[float, float]


def _frames() -> List[Frame]:
    """Scans of the clustering scene from (0, 0, 0) onwards, the robot walking along x at
    0.3 m/s and the scene's pedestrians moving, 10 Hz."""
    world = clustering_scene(0)
    lidar = Lidar()
    frames = []
    for i in range(FRAMES):
        pose = (0.03 * i, 0.0, 0.0)
        frames.append((lidar.scan(world, pose, t=0.1 * i), pose))
    return frames


def _perception() -> hexguide.Perception:
    return hexguide.Perception(hexguide.PerceptionConfig(resolution=RESOLUTION))


def _planner() -> hexguide.FCMPC:
    # Without OSQP's wall-clock time limit: a solve preempted on a loaded machine must not stop
    # early and make the threaded sequence differ from the single-threaded one.
    return hexguide.FCMPC(hexguide.MPCConfig(osqp_time_limit=0.0))


def _solve(planner: hexguide.FCMPC) -> hexguide.MPCSolution:
    return planner.solve(STATE, V_TGT, REFERENCE, OBSTACLES)


def test_perception_thread_runs_beside_the_planner():
    frames = _frames()

    # Single-threaded reference of the perception sequence (the sliding window makes each
    # frame depend on the ones before it).
    reference = _perception()
    expected = []
    for cloud, pose in frames:
        result = reference.process(cloud, pose)
        expected.append((result.ellipses.copy(), result.labels.copy()))

    perception = _perception()
    seen: List[Tuple[np.ndarray, np.ndarray]] = []
    perception_calls: List[Interval] = []
    errors: List[BaseException] = []

    def perceive() -> None:
        try:
            for cloud, pose in frames:
                t0 = time.perf_counter()
                result = perception.process(cloud, pose)
                t1 = time.perf_counter()
                perception_calls.append((t0, t1))
                # the grids are views of the stage's buffers, overwritten by the next call
                seen.append((result.ellipses.copy(), result.labels.copy()))
        except BaseException as error:  # re-raised in the main thread
            errors.append(error)

    planner = _planner()
    commands: List[np.ndarray] = []
    inputs: List[np.ndarray] = []
    planner_calls: List[Interval] = []
    switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(1.0)
    try:
        thread = threading.Thread(target=perceive, name="perception")
        thread.start()
        while len(planner_calls) < MAX_CYCLES:
            if not thread.is_alive() and len(planner_calls) >= MIN_CYCLES:
                break
            t0 = time.perf_counter()
            solution = _solve(planner)
            t1 = time.perf_counter()
            planner_calls.append((t0, t1))
            commands.append(solution.command.copy())
            inputs.append(solution.inputs.copy())
            time.sleep(1e-4)  # let the perception thread have the GIL between cycles
        thread.join(timeout=30.0)
    finally:
        sys.setswitchinterval(switch_interval)
    assert not thread.is_alive(), "the perception thread did not finish"
    if errors:
        raise errors[0]

    # (a) every frame as in one thread
    assert len(seen) == FRAMES
    for i, ((ellipses, labels), (want_ellipses, want_labels)) in enumerate(zip(seen, expected)):
        assert ellipses.shape == want_ellipses.shape, f"frame {i}"
        np.testing.assert_allclose(ellipses, want_ellipses, rtol=0, atol=1e-9, err_msg=f"frame {i}")
        np.testing.assert_array_equal(labels, want_labels, err_msg=f"frame {i}")
    assert all(len(e) >= 10 for e, _ in seen), "the scene should give many obstacles"

    # (b) every cycle finite and as in one thread
    alone = _planner()
    for i, (command, plan) in enumerate(zip(commands, inputs)):
        assert np.isfinite(command).all() and np.isfinite(plan).all(), f"cycle {i}"
        solution = _solve(alone)
        np.testing.assert_allclose(command, solution.command, rtol=0, atol=1e-9, err_msg=f"{i}")
        np.testing.assert_allclose(plan, solution.inputs, rtol=0, atol=1e-9, err_msg=f"{i}")

    # (c) at least one whole MPC cycle inside one perception call
    inside = [
        (a0, a1)
        for a0, a1 in planner_calls
        if any(p0 <= a0 and a1 <= p1 for p0, p1 in perception_calls)
    ]
    assert inside, (
        f"no MPC cycle ran inside a perception call ({len(planner_calls)} cycles, "
        f"{len(perception_calls)} perception calls): the perception kernels hold the GIL"
    )
