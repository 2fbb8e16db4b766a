"""The planner's result depends on its input and history only: `reset()` makes it a fresh planner
bit for bit, and machine load changes nothing (the cycle's deadline is an iteration budget, not
a clock)."""

from __future__ import annotations

import threading
from typing import Any, Dict, List

import numpy as np
import pytest

from hexguide.planning.mpc import FCMPC, MPCConfig, MPCSolution, rollout

VARIANTS = [("robot", "hard"), ("robot", "soft"), ("robot_user", "hard"), ("robot_user", "soft")]
TIMINGS = ("solve_time", "cycle_time")


def _config(cbf: str, constraint: str) -> MPCConfig:
    return MPCConfig(horizon=15, cbf=cbf, cbf_constraint=constraint, a_max=1.0, alpha_max=2.0)


def _scene(seed: int, z: int):
    """Pedestrians heading for the robot and the user, a straight route, a drifting push."""
    rng = np.random.default_rng(seed)
    m = 5
    angle = rng.uniform(-np.pi, np.pi, m)
    target = np.array([[0.0, 0.0], [-0.9, 0.0]])[rng.integers(0, 2, m)]
    start = target + rng.uniform(1.8, 3.5, (m, 1)) * np.stack([np.cos(angle), np.sin(angle)], 1)
    velocity = (target - start) / rng.uniform(3.0, 8.0, (m, 1))
    shapes = np.stack([rng.uniform(0.2, 0.45, m), rng.uniform(0.15, 0.2, m), rng.uniform(-1, 1, m)])

    def obstacles(i: int) -> np.ndarray:
        t = (i + np.arange(z + 1)) * 0.1
        out = np.zeros((m, z + 1, 5))
        out[..., :2] = start[:, None] + velocity[:, None] * t[None, :, None]
        out[..., 2:] = shapes.T[:, None]
        return out

    def reference(x: np.ndarray) -> np.ndarray:
        ref = np.zeros((z + 1, 3))
        ref[:, 0] = x[0] + 0.04 * np.arange(z + 1)
        return ref

    push = rng.uniform(-0.3, 0.4, 3)
    return obstacles, reference, lambda i: push * np.cos(0.1 * i)


def _loop(planner: FCMPC, seed: int, cycles: int) -> List[MPCSolution]:
    obstacles, reference, push = _scene(seed, planner.config.horizon)
    x = np.zeros(3)
    out = []
    for i in range(cycles):
        sol = planner.solve(x, push(i), reference(x), obstacles(i), cane_angle=0.05 * np.sin(i))
        out.append(sol)
        x = rollout(x, sol.command[None], planner.config.dt)[1]
    return out


def _fields(sol: MPCSolution) -> Dict[str, Any]:
    return {k: v for k, v in vars(sol).items() if k not in TIMINGS}


def _assert_identical(a: List[MPCSolution], b: List[MPCSolution]) -> None:
    assert len(a) == len(b)
    for i, (x, y) in enumerate(zip(a, b)):
        fx, fy = _fields(x), _fields(y)
        assert fx.keys() == fy.keys()
        for key in fx:
            if isinstance(fx[key], np.ndarray):
                assert np.array_equal(fx[key], fy[key]), f"cycle {i}: {key} differs"
            else:
                assert fx[key] == fy[key], f"cycle {i}: {key} differs: {fx[key]} != {fy[key]}"


@pytest.mark.parametrize("cbf,constraint", VARIANTS)
def test_reset_reproduces_a_fresh_planner(cbf, constraint):
    cfg = _config(cbf, constraint)
    used = FCMPC(cfg)
    # a history that leaves every kind of state behind: warm duals and margins, a plan, OSQP's
    # adapted step size, an elastic restoration or fallback, a rejected call
    history = _loop(used, seed=1, cycles=25)
    assert any(s.iterations > 0 for s in history)
    with pytest.raises(ValueError):
        used.solve([0.0, np.nan, 0.0], np.zeros(3))
    used.reset()
    assert np.array_equal(used.last_command, np.zeros(3))
    after_reset = _loop(used, seed=2, cycles=12)
    fresh = _loop(FCMPC(cfg), seed=2, cycles=12)
    _assert_identical(after_reset, fresh)
    # and the history did matter: without the reset the same cycles plan differently
    unreset = FCMPC(cfg)
    _loop(unreset, seed=1, cycles=25)
    continued = _loop(unreset, seed=2, cycles=12)
    assert any(
        not np.array_equal(x.inputs, y.inputs) or x.iterations != y.iterations
        for x, y in zip(continued, fresh)
    )


def _busy(stop: threading.Event, counts: List[int], index: int) -> None:
    """CPU load that runs beside the planner: BLAS products release the GIL."""
    a = np.random.default_rng(index).random((300, 300))
    while not stop.is_set():
        a = a @ a
        a /= np.abs(a).max()
        counts[index] += 1


@pytest.mark.parametrize("cbf,constraint", [("robot_user", "soft"), ("robot_user", "hard")])
def test_two_busy_threads_change_no_plan(cbf, constraint):
    # the default settings, time limits included: nothing is lifted for the test
    cfg = MPCConfig(cbf=cbf, cbf_constraint=constraint, a_max=1.0, alpha_max=2.0)
    assert cfg.osqp_time_limit == MPCConfig().osqp_time_limit
    unloaded = _loop(FCMPC(cfg), seed=3, cycles=30)
    stop = threading.Event()
    counts = [0, 0]
    threads = [threading.Thread(target=_busy, args=(stop, counts, i)) for i in range(2)]
    for thread in threads:
        thread.start()
    try:
        while min(counts) == 0:  # both are running before the planner starts
            stop.wait(0.001)
        started = list(counts)
        loaded = _loop(FCMPC(cfg), seed=3, cycles=30)
        during = [c - s for c, s in zip(counts, started)]
    finally:
        stop.set()
        for thread in threads:
            thread.join()
    assert min(during) > 0, "the load did not run while the planner did"
    _assert_identical(unloaded, loaded)
