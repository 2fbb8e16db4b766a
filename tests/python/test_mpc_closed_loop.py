"""Closed-loop behaviour on the exact nonlinear model (eq. 12): each cycle's command is applied to
the true kinematics and the obstacles move as predicted."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Callable, Dict, List, Optional

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hexguide.bench.mpc_conflict import posts
from hexguide.planning.cbf import cbf_robot, cbf_user
from hexguide.planning.mpc import FCMPC, MPCConfig, rollout
from hexguide.planning.route import Route
from hexguide.sim.user import CaneUser, CaneUserConfig

DT = 0.1


def _step(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return rollout(x, u[None], DT)[1]


def _run(
    mpc: FCMPC,
    x0,
    steps: int,
    v_tgt: Callable[[int], np.ndarray],
    obstacles: Optional[Callable[[int], np.ndarray]] = None,
    reference: Optional[Callable[[np.ndarray], np.ndarray]] = None,
    rigid_user: bool = False,
) -> Dict[str, np.ndarray]:
    """Closed loop; h of robot and user (min over obstacles) on the true trajectory. The true
    user is the simulator's (`CaneUser`: pulled along the cane from the hinge, a model the
    planner does not share), and its cane angle is what the planner is given each cycle;
    `rigid_user` instead fixes the user straight behind the robot at `s` (the rigid cane's own
    world, where that model is exact)."""
    cfg = mpc.config
    x = np.asarray(x0, dtype=float)
    user = CaneUser(x, CaneUserConfig(hinge_offset=cfg.hinge_offset, cane_length=cfg.cane_length))
    log: Dict[str, List] = {"x": [x], "u": [], "h_r": [], "h_u": [], "status": [], "plan": []}
    for i in range(steps):
        obs = obstacles(i) if obstacles else None
        ref = reference(x) if reference else None
        phi = 0.0 if rigid_user else user.cane_angle(x)
        sol = mpc.solve(x, v_tgt(i), ref, obs, phi)
        log["u"].append(sol.command)
        log["status"].append(sol.status)
        log["plan"].append(sol.inputs)
        if obs is not None and len(obs):
            log["h_r"].append(float(np.min(cbf_robot(x, obs[:, 0], cfg.d_safe_robot)[0])))
            if rigid_user:
                h_u = cbf_user(x, obs[:, 0], cfg.d_safe_user, cfg.s)[0]
            else:
                h_u = cbf_robot(np.array([*user.position, x[2]]), obs[:, 0], cfg.d_safe_user)[0]
            log["h_u"].append(float(np.min(h_u)))
        x = _step(x, sol.command)
        user.follow(x)
        log["x"].append(x)
    return {k: np.array(v) for k, v in log.items()}


def _moving(centres: np.ndarray, velocities: np.ndarray, axes: np.ndarray, z: int):
    """Constant-velocity ellipses; the prediction at cycle i covers t = (i..i+Z) * dt."""

    def at(i: int) -> np.ndarray:
        t = (i + np.arange(z + 1)) * DT
        out = np.zeros((len(centres), z + 1, 5))
        out[..., :2] = centres[:, None, :] + velocities[:, None, :] * t[None, :, None]
        out[..., 2:] = axes[:, None, :]
        return out

    return at


def test_force_compliance_only_follows_v_tgt_and_decays_with_mu():
    cfg = MPCConfig.for_functions(fc=True, gn=False, oa=False, horizon=20, S=0.05, mu=0.85)
    mpc = FCMPC(cfg)
    push = np.array([0.4, -0.15, 0.3])
    log = _run(mpc, [0, 0, 0], 60, lambda i: push if i < 30 else np.zeros(3))
    u = log["u"]
    # while pushed, the command converges to v_tgt
    np.testing.assert_allclose(u[29], push, atol=0.01)
    # and the plan decays as mu^k v_tgt (not held at v_tgt)
    plan = log["plan"][29]
    expected = cfg.mu ** np.arange(20)[:, None] * push[None, :]
    assert np.max(np.abs(plan - expected)) < 0.05
    assert np.max(np.abs(plan[-1])) < 0.3 * np.max(np.abs(push))
    # after release, the command decays monotonically to rest
    speed = np.abs(u[30:])
    assert np.all(np.diff(speed, axis=0) <= 1e-6)
    assert np.max(speed[-1]) < 1e-3
    # and the robot moved as the exact model says, along the rotating heading
    assert log["x"][-1][2] > 0.5


def test_global_navigation_only_follows_a_curved_route_and_stops_at_its_end():
    # a straight metre, a quarter circle of radius 2 m turning left, a straight 1.5 m
    arc = np.linspace(-math.pi / 2, 0.0, 25)
    quarter = np.stack([2.0 * np.cos(arc), 2.0 * np.sin(arc)], axis=1)
    route = Route(np.concatenate([[[-1.0, -2.0]], quarter, [[2.0, 1.5]]]))
    cfg = MPCConfig.for_functions(fc=False, gn=True, oa=False, horizon=20, S=0.5)
    mpc = FCMPC(cfg)
    progress = {"s": 0.0}

    def reference(x):
        ref, s0 = route.reference(x[:2], cfg.horizon, DT, 0.4, s_hint=progress["s"])
        progress["s"] = s0
        return ref

    log = _run(mpc, [-1.0, -2.0, 0.0], 220, lambda i: np.zeros(3), reference=reference)
    xs = log["x"]
    samples = route.point(np.linspace(0, route.length, 2000))[:, :2]
    cross_track = np.min(np.linalg.norm(xs[:, None, :2] - samples[None], axis=2), axis=1)
    assert np.max(cross_track) < 0.12
    np.testing.assert_allclose(xs[-1, :2], [2.0, 1.5], atol=0.03)
    assert np.max(np.abs(log["u"][-1])) < 0.02
    assert abs(xs[-1, 2] - math.pi / 2) < 0.1  # faces along the last segment


def _crossing(cbf: str, model: str = "trailer"):
    """Robot pushed along +x at 0.5 m/s; a pedestrian crosses y at 1 m/s timed to pass behind
    the robot, through the user."""
    cfg = MPCConfig.for_functions(
        fc=True,
        gn=False,
        oa=True,
        horizon=20,
        cbf=cbf,
        cbf_constraint="soft",
        m_max=2,
        s=0.9,
        user_model=model,
    )
    mpc = FCMPC(cfg)
    obstacles = _moving(
        np.array([[3.0, -7.8 + 0.0]]), np.array([[0.0, 1.0]]), np.array([[0.3, 0.25, 0.0]]), 20
    )
    return _run(mpc, [0, 0, 0], 140, lambda i: np.array([0.5, 0.0, 0.0]), obstacles)


def test_pedestrian_crossing_robot_user_keeps_the_user_safe_where_robot_only_does_not():
    robot_only = _crossing("robot")
    both = _crossing("robot_user")
    assert np.min(robot_only["h_r"]) >= -1e-3
    assert np.min(robot_only["h_u"]) < -0.1  # the user is walked into the pedestrian
    assert np.min(both["h_u"]) >= -1e-3
    # the user's slack is priced a hundred times the robot's: the robot gives up a little of
    # its own margin (1 cm when measured) to keep the user's
    assert np.min(both["h_r"]) >= -0.02
    assert both["x"][-1][0] > 3.5  # and the pair still gets past the crossing
    # the rigid cane's planner believes it swings the user aside; the real user is walked into
    # the pedestrian
    rigid = _crossing("robot_user", "rigid")
    assert np.min(rigid["h_u"]) < -0.1


def _squeeze(kappa_robot: float, kappa_user: float, **overrides):
    """Robot and user between two rows of large round posts, 1.1 m apart face to face: the robot
    needs x <= -0.25, the user x >= 0.2, so no pose keeps both safe (h_r = -0.25, h_u = -0.2 at
    the start). Sideways motion gains nothing along a row and the yaw limit keeps the cane from
    turning across the gap. The planner runs with its default OSQP settings (iteration cap
    and budget included)."""
    cfg, cycles, v_tgt, _, obstacles = posts(kappa_robot, kappa_user, **overrides)
    assert cfg.sqp_iteration_budget == MPCConfig().sqp_iteration_budget
    return _run(FCMPC(cfg), [0, 0, 0], cycles, v_tgt, obstacles)


def _violation(h: np.ndarray) -> float:
    return float(np.mean(np.maximum(-np.asarray(h), 0.0)))


def test_disjoint_safe_sets_put_the_user_first():
    user_first = _squeeze(1e2, 1e5)
    # every cycle planned within the real-time iteration budget, none fell back
    assert set(user_first["status"]) <= {"solved", "solved_inaccurate"}
    h_u, h_r = user_first["h_u"], user_first["h_r"]
    assert h_u[0] == pytest.approx(-0.2) and h_r[0] == pytest.approx(-0.25)
    # the prioritised user's violation never grows; the robot's does, and is the larger one
    assert np.min(h_u) >= h_u[0] - 0.01
    assert np.min(h_r) < h_r[0] - 0.05
    assert _violation(h_u) < 0.25 * _violation(h_r)
    # the priority follows kappa_2 / kappa_1: swapped weights swap the roles
    robot_first = _squeeze(1e5, 1e2)
    assert set(robot_first["status"]) <= {"solved", "solved_inaccurate"}
    h_u, h_r = robot_first["h_u"], robot_first["h_r"]
    assert np.min(h_r) >= h_r[0] - 0.01
    assert np.min(h_u) < h_u[0] - 0.05
    assert _violation(h_r) < 0.25 * _violation(h_u)


def test_the_contact_floor_holds_both_agents_where_the_posts_left_them():
    """The same squeeze with the contact floor under the posts' barriers: both agents start
    below it (h_r = -0.25 and h_u = -0.2, the floor at -0.02), so neither may go deeper than the
    linearisation's drift (a few mm over the 40 cycles, each agent's climb pushing the other
    down), and the robot no longer gives its own clearance up for its user's."""
    held = _squeeze(1e2, 1e5, contact_floor="static")
    assert set(held["status"]) <= {"solved", "solved_inaccurate"}
    h_u, h_r = held["h_u"], held["h_r"]
    assert np.min(h_r) >= h_r[0] - 5e-3
    assert np.min(h_u) >= h_u[0] - 5e-3
    free = _squeeze(1e2, 1e5)
    assert np.min(free["h_r"]) < h_r[0] - 0.05


@settings(max_examples=16, deadline=None)
@given(st.integers(0, 100_000), st.sampled_from(["robot", "robot_user"]))
@example(2280, "robot_user")  # pedestrians squeeze the pair until the hard QP is infeasible
def test_hard_barriers_keep_h_positive(seed, cbf):
    """delta = 0 (hard) and h > 0 at the start: h stays positive (eq. 23) in closed loop for as
    long as the QP is feasible. Eq. 23 presupposes a solution: once moving obstacles close in
    until no input keeps every hard row (the paper's case for soft barriers), the planner stops
    and the obstacle may reach it, which this test does not count against the invariance."""
    rng = np.random.default_rng(seed)
    cfg = MPCConfig.for_functions(
        fc=True,
        gn=False,
        oa=True,
        horizon=15,
        cbf=cbf,
        cbf_constraint="hard",
        m_max=4,
        a_max=1.0,
        alpha_max=2.0,
        # forward invariance is a property of the model: run it where the model is exact, the
        # rigid cane's world (the true user straight behind)
        user_model="rigid",
    )
    mpc = FCMPC(cfg)
    m = 4
    centres = np.zeros((m, 2))
    for j in range(m):
        while True:
            c = rng.uniform(-3, 3, 2)
            user = np.array([-cfg.s, 0.0])
            if min(np.linalg.norm(c), np.linalg.norm(c - user)) > 1.3:
                break
        centres[j] = c
    vel = rng.uniform(-0.15, 0.15, (m, 2))
    axes = np.stack([rng.uniform(0.2, 0.5, m), rng.uniform(0.1, 0.2, m), rng.uniform(-1, 1, m)], 1)
    obstacles = _moving(centres, vel, axes, cfg.horizon)
    direction = rng.uniform(-math.pi, math.pi)
    push = np.array([0.6 * math.cos(direction), 0.6 * math.sin(direction), rng.uniform(-0.5, 0.5)])
    log = _run(mpc, [0, 0, 0], 50, lambda i: push, obstacles, rigid_user=True)
    fallbacks = [i for i, s in enumerate(log["status"]) if s.startswith("fallback")]
    feasible = fallbacks[0] if fallbacks else len(log["status"])
    assert feasible >= 20  # the runs exercise the barriers for a while before any squeeze
    # states 0..feasible were all reached under QP solutions
    h_r = log["h_r"][: feasible + 1]
    h_u = log["h_u"][: feasible + 1]
    assert h_r[0] > 0 and h_u[0] > 0
    assert np.min(h_r) > 0
    if cbf == "robot_user":
        assert np.min(h_u) > 0
    # and the one-step condition of eq. 23 holds on the true model
    assert np.all(h_r[1:] >= (1 - cfg.beta) * h_r[:-1] - 2e-3)
    if cbf == "robot_user":
        assert np.all(h_u[1:] >= (1 - cfg.beta) * h_u[:-1] - 2e-3)


def test_replace_keeps_validation():
    cfg = MPCConfig()
    try:
        replace(cfg, mu=2.0)
    except ValueError as error:
        assert "mu" in str(error)
    else:
        raise AssertionError("replace() skipped validation")
