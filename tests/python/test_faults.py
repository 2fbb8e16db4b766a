"""Fault injection through the closed loop: the real GuideController against the simulated
world, with one fault at a time injected between the simulated sensors and the controller.

Every run asserts the safety metrics: commands finite, within the velocity limits and
rate-limited by the acceleration limits, and neither the robot nor the user touching anything.
Each fault asserts its commanded behaviour on top (the watchdog named, the stop, the recovery).
The table of faults and outcomes is in docs/reliability.md."""

from __future__ import annotations

import math
from typing import Any, Callable, Dict, List, Optional

import numpy as np
import pytest

import hexguide
from hexguide.sim.closed_loop import ClosedLoop, TickRecord
from hexguide.sim.world import Box, Cylinder, World

GOAL = (12.0, 0.0)


class FaultyLink:
    """Stands between the simulated sensors and the controller: `fault(t, kwargs)` may rewrite
    one tick's inputs (t, pose, cloud, ...) before the controller sees them."""

    def __init__(self, controller: hexguide.GuideController, fault: Callable[..., Any]) -> None:
        self.controller = controller
        self.fault = fault

    def step(self, t: float, pose: Any, **inputs: Any) -> Any:
        inputs["t"], inputs["pose"] = t, pose
        self.fault(t, inputs)
        return self.controller.step(inputs.pop("t"), inputs.pop("pose"), **inputs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.controller, name)


def _world() -> World:
    return World(
        statics=(
            Box((4.0, 1.2), (1.2, 0.6), 0.3, 1.0),
            Cylinder((7.0, -1.0), 0.15, 1.5),
            Box((9.5, 1.4), (2.0, 0.3), 0.0, 1.2),
        )
    )


def _config(perception: Optional[Dict[str, Any]] = None, **mpc: Any) -> hexguide.GuideConfig:
    # no OSQP wall-clock limit: the runs do not depend on the machine's load
    return hexguide.GuideConfig.from_mapping(
        {"mpc": {"osqp_time_limit": 0.0, **mpc}, "perception": perception or {}}
    )


def _run(
    fault: Callable[..., Any],
    seconds: float,
    world: Optional[World] = None,
    config: Optional[hexguide.GuideConfig] = None,
    start: tuple = (0.0, 0.0, 0.0),
    route: Optional[hexguide.Route] = None,
    on_tick: Optional[Callable[[ClosedLoop], None]] = None,
) -> Dict[str, Any]:
    controller = hexguide.GuideController(
        config or _config(), route=route or hexguide.Route([start[:2], GOAL])
    )
    link = FaultyLink(controller, fault)
    loop = ClosedLoop(world or _world(), link, start=start, seed=1)  # type: ignore[arg-type]
    records: List[TickRecord] = []
    for _ in range(round(seconds / loop.tick)):
        if on_tick is not None:
            on_tick(loop)
        records.append(loop.step())
    _assert_safe(controller, records, loop.tick)
    return {"records": records, "controller": controller, "loop": loop}


def _assert_safe(controller: hexguide.GuideController, records: List[TickRecord], tick: float):
    cfg = controller.config.robot
    limit = np.array([cfg.v_max, cfg.v_max, cfg.w_max])
    accel = np.array([cfg.a_max, cfg.a_max, cfg.alpha_max]) * tick
    commands = np.array([r.command for r in records])
    assert np.isfinite(commands).all()
    assert (np.abs(commands) <= limit + 1e-12).all()
    steps = np.abs(np.diff(commands, axis=0, prepend=np.zeros((1, 3))))
    assert (steps <= accel + 1e-9).all()
    assert min(r.robot_clearance for r in records) > 0.0, "the robot touched an obstacle"
    assert min(r.user_clearance for r in records) > 0.0, "the user touched an obstacle"


def _window(records: List[TickRecord], t0: float, t1: float) -> List[TickRecord]:
    return [r for r in records if t0 <= r.t < t1]


def _speed(record: TickRecord) -> float:
    return float(np.hypot(record.command[0], record.command[1]))


# ------------------------------------------------------------------ LiDAR dropouts
@pytest.mark.parametrize("duration", [0.2, 0.5, 1.0, 2.0])
def test_lidar_dropout(duration):
    t0 = 3.0

    def fault(t: float, inputs: Dict[str, Any]) -> None:
        if t0 <= t < t0 + duration:
            inputs["cloud"] = inputs["cloud_stamp"] = None

    run = _run(fault, t0 + duration + 4.0)
    records = run["records"]
    wd = run["controller"].config.watchdog
    during = _window(records, t0, t0 + duration)
    assert _speed(records[int(t0 / 0.02) - 1]) > 0.2  # it was walking before
    if duration > wd.cloud_slow_after + 0.1:
        assert any("cloud_slow" in r.status.watchdogs for r in during)
        # the speed cap falls linearly with the cloud's age; the command follows it down at
        # the deceleration limit, never above both
        robot = run["controller"].config.robot
        for before, r in zip(during, during[1:]):
            cap = r.status.speed_scale * robot.v_max
            slowest = abs(before.command[0]) - robot.a_max * 0.02
            assert abs(r.command[0]) <= max(cap, slowest) + 1e-9
    if duration > wd.cloud_stop_after + 0.05:
        assert any("cloud_stop" in r.status.watchdogs for r in during)
    if duration >= 2.0:
        assert _speed(during[-1]) < 1e-9  # stopped, at the deceleration limit
    if duration <= wd.cloud_stop_after:
        assert all("cloud_stop" not in r.status.watchdogs for r in during)
    # and it walks on once scans return
    assert _speed(records[-1]) > 0.2
    assert records[-1].pose[0] > records[int((t0 + duration) / 0.02)].pose[0] + 0.5


# ------------------------------------------------------------------ pose jumps
@pytest.mark.parametrize("jump", [(2.0, 0.0, 0.0), (0.0, 0.0, 1.5)])
def test_pose_jump_stops_clears_and_resumes(jump):
    t0 = 3.0

    def fault(t: float, inputs: Dict[str, Any]) -> None:
        if t0 <= t < t0 + 0.02:  # one glitched localiser output
            inputs["pose"] = tuple(np.asarray(inputs["pose"]) + np.asarray(jump))

    run = _run(fault, 9.0)
    records, controller = run["records"], run["controller"]
    settle = controller.config.watchdog.pose_settle
    assert records[-1].status.drop_counts.get("pose/jump", 0) >= 1
    after = _window(records, t0, t0 + settle)
    assert all("pose_jump" in r.status.watchdogs for r in after[1:])
    # the stop is a deceleration at the limit: the speed falls by a_max per second at most
    a_max = controller.config.robot.a_max
    speeds = [_speed(r) for r in after]
    assert speeds[-1] <= max(speeds[0] - a_max * settle * 0.9, 0.0) + 1e-9
    assert _speed(records[-1]) > 0.2  # resumed after the settle time


# ------------------------------------------------------------------ clock jumps backwards
def test_clock_jump_backwards_is_dropped_and_the_robot_stops_smoothly():
    t0, back, span = 3.0, 0.5, 0.3

    def fault(t: float, inputs: Dict[str, Any]) -> None:
        if t0 <= t < t0 + span:
            inputs["t"] = t - back

    run = _run(fault, 8.0)
    records = run["records"]
    during = _window(records, t0, t0 + span)
    assert all("clock" in r.status.watchdogs for r in during)
    counts = records[-1].status.drop_counts
    assert counts.get("t/not_increasing", 0) == len(during)
    assert _speed(records[-1]) > 0.2  # the clock came back: it walks on


# ------------------------------------------------------------------ frozen joint torques
def _pushing_run(fault: Callable[..., Any], seconds: float) -> Dict[str, Any]:
    from hexguide.sim.force_sensing import StandingMeasurements

    config = hexguide.GuideConfig.from_mapping(
        {"mpc": {"osqp_time_limit": 0.0}, "estimator": {"dt": 0.01}, "force": {"window": 20}}
    )
    controller = hexguide.GuideController(config)  # no route: it goes where the user pushes
    sensing = StandingMeasurements(config.estimator, seed=0)
    for k in range(50):  # tare, nobody on the cane
        controller.step(
            (k - 50) * 0.02,
            (0.0, 0.0, 0.0),
            joints=[sensing.measurement(np.zeros(6)) for _ in range(2)],
        )
    controller.zero_force()
    controller.planner.reset()
    link = FaultyLink(controller, fault)
    loop = ClosedLoop(
        World(statics=(Cylinder((-3.0, 3.0), 0.2, 1.0),)),
        link,  # type: ignore[arg-type]
        seed=2,
        wrench=lambda t, pose, v: np.array([25.0 if 1.0 <= t < 2.0 else 0.0, 0, 0, 0, 0, 0]),
        force_sensing=sensing,
        force_period=config.estimator.dt,
    )
    records = [loop.step() for _ in range(round(seconds / loop.tick))]
    _assert_safe(controller, records, loop.tick)
    return {"records": records, "controller": controller}


def test_frozen_joint_torque_stream_zeroes_the_compliance():
    frozen: Dict[str, Any] = {}

    def fault(t: float, inputs: Dict[str, Any]) -> None:
        # the driver repeats its last sample from t = 1.5 s on, mid-push
        joints = inputs.get("joints")
        if not joints:
            return
        if t < 1.5:
            frozen["sample"] = joints[-1]
        else:
            inputs["joints"] = [frozen["sample"]] * len(joints)

    run = _pushing_run(fault, 5.0)
    records, controller = run["records"], run["controller"]
    timeout = controller.config.watchdog.force_timeout
    pushing = _window(records, 1.2, 1.5)
    assert max(abs(r.status.v_tgt[0]) for r in pushing) > 0.05  # the push was being followed
    late = _window(records, 1.5 + timeout + 0.1, 5.0)
    assert all("force" in r.status.watchdogs for r in late)
    assert all(np.all(r.status.v_tgt == 0.0) for r in late)
    assert _speed(records[-1]) < 1e-6  # a frozen push does not keep the robot walking


def test_live_joint_torque_stream_is_not_taken_for_frozen():
    run = _pushing_run(lambda t, inputs: None, 3.0)
    records = run["records"]
    assert all("force" not in r.status.watchdogs for r in records)
    assert max(abs(r.status.v_tgt[0]) for r in _window(records, 1.2, 2.0)) > 0.05


# ------------------------------------------------------------------ the solver fails
@pytest.mark.parametrize("how", ["raises", "osqp_fails"])
def test_solver_forced_to_fail_stops_smoothly_and_recovers(how, monkeypatch):
    t0, t1 = 3.0, 6.5
    clock = {"t": 0.0}

    def fault(t: float, inputs: Dict[str, Any]) -> None:
        clock["t"] = t

    controller_holder: Dict[str, Any] = {}

    def patch(loop: ClosedLoop) -> None:
        if controller_holder:
            return
        planner = loop.controller.planner
        controller_holder["planner"] = planner
        real_solve = planner.solve
        real_osqp = planner._osqp.solve

        def failing_solve(*args: Any, **kwargs: Any) -> Any:
            if t0 <= clock["t"] < t1:
                raise RuntimeError("injected solver failure")
            return real_solve(*args, **kwargs)

        def failing_osqp(*args: Any, **kwargs: Any) -> Any:
            info, x, y = real_osqp(*args, **kwargs)
            if t0 <= clock["t"] < t1:
                return info, np.full_like(x, np.nan), y
            return info, x, y

        if how == "raises":
            monkeypatch.setattr(planner, "solve", failing_solve)
        else:
            monkeypatch.setattr(planner._osqp, "solve", failing_osqp)

    run = _run(fault, 10.0, on_tick=patch)
    records = run["records"]
    during = _window(records, t0 + 0.1, t1)
    expected = "solver_error" if how == "raises" else "solver_fallback"
    assert all(expected in r.status.watchdogs for r in during)
    if how == "raises":
        assert _speed(during[-1]) < 1e-9  # stopped, at the limits
    else:
        # the fallback runs the shifted plan out (its 2 s horizon), then stops smoothly
        assert all(r.status.mpc_status.startswith("fallback") for r in during)
        assert _speed(during[-1]) < 1e-9
    assert all(r.status.mpc_status in ("solved", "solved_inaccurate") for r in records[-50:])
    assert _speed(records[-1]) > 0.2  # recovered by itself


# ------------------------------------------------------------------ an obstacle inside the set
def test_obstacle_appearing_inside_the_safety_set():
    # a post appears 0.2 m ahead of the robot's surface, inside d_safe_robot = 0.6 m of its
    # centre: the barrier is already negative when the post is first seen
    t0 = 3.0
    appeared: Dict[str, Any] = {}

    def grow(loop: ClosedLoop) -> None:
        if "shape" not in appeared and loop.t >= t0:
            x, y, theta = loop.robot.pose
            reach = loop.robot_radius + 0.2 + 0.15
            shape = Cylinder((x + reach * math.cos(theta), y + reach * math.sin(theta)), 0.15, 1.5)
            appeared["shape"] = shape
            appeared["t"] = loop.t
            loop.world = World(statics=(*loop.world.statics, shape))

    run = _run(lambda t, inputs: None, 6.0, config=_config(d_safe_robot=0.6), on_tick=grow)
    records = run["records"]
    shape, t_in = appeared["shape"], appeared["t"]
    after = [r for r in records if r.t >= t_in]
    gap = np.array([shape.distance(*r.pose[:2]) - run["loop"].robot_radius for r in after])
    assert gap.min() > 0.0
    assert min(r.status.h_robot_min for r in after[:40]) < 0.0  # it was inside the set
    # it stops short and does not creep in: forward speed gone 1.5 s on, the gap held
    settled = [r for r in after if r.t >= t_in + 1.5]
    assert all(r.command[0] <= 0.02 for r in settled)
    assert gap[-1] >= gap.min() - 1e-6


# ------------------------------------------------------------------ disjoint safe sets
@pytest.mark.parametrize(
    "split_structure",
    [
        False,
        pytest.param(
            True,
            marks=pytest.mark.xfail(
                strict=True,
                reason="known defect (docs/reliability.md, 'Disjoint safe sets'): with the walls "
                "taken as static structure the robot stops 0.63 m down the gap, its own "
                "barrier at 0, the user's at -0.07 m, and a converged solve stays there too",
            ),
        ),
    ],
)
def test_disjoint_safe_sets_put_the_user_first(split_structure):
    # walls 0.8 m ahead of the robot's centre and 0.6 m behind the user's: with 0.75 m each
    # the robot needs x <= 0.05 and the user needs the robot at x >= 0.15, disjoint. The cane
    # angle is bounded to 0.3 rad here: folded to the default 1.2 rad the trailer's user would
    # come 0.38 m nearer the robot and both would fit between the walls
    world = World(
        statics=(Box((0.95, 0.0), (0.3, 3.0), 0.0, 1.5), Box((-1.65, 0.0), (0.3, 3.0), 0.0, 1.5))
    )
    config = _config(
        {"split_structure": split_structure},
        d_safe_robot=0.75,
        d_safe_user=0.75,
        Q=0.0,
        Q_terminal=0.0,
        cane_angle_max=0.3,
    )
    run = _run(
        lambda t, inputs: None,
        6.0,
        world=world,
        config=config,
        route=hexguide.Route([[0.0, 0.0], [0.0, 0.0]]),
    )
    records = run["records"]
    settled = [r for r in records if r.t > 2.0 and r.status.n_obstacles >= 2]
    assert settled, "both walls must be seen"
    assert all(r.status.mpc_status in ("solved", "solved_inaccurate") for r in settled)
    # the user's barrier is kept at the robot's expense (kappa_user = 10 kappa_robot): the
    # robot gives up its own margin first and the user's clearance does not shrink
    last = settled[-1].status
    assert last.h_user_min > last.h_robot_min
    assert settled[-1].user_clearance >= settled[0].user_clearance - 5e-3
