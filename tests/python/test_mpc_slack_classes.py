"""Soft barriers with a slack per kind of obstacle (`MPCConfig.slack_classes`): the slack that
lets the robot give way inside a walker's safety distance must not relax a wall's barrier."""

from __future__ import annotations

import numpy as np
import pytest

from hexguide.planning.mpc import FCMPC, MPCConfig
from hexguide.planning.mpc.exact import PlanCost, evaluate

Z = 20


def _corridor() -> np.ndarray:
    """Walls 0.8 m either side of the robot's way (static) and a walker coming head-on, a little
    off the centre line (moving): giving way pushes the robot towards the right-hand wall."""
    t = np.arange(Z + 1) * 0.1
    walls = np.zeros((2, Z + 1, 5))
    walls[:, :, 0] = 1.0
    walls[0, :, 1] = 0.8
    walls[1, :, 1] = -0.8
    walls[:, :, 2] = 3.0
    walls[:, :, 3] = 0.1
    walker = np.zeros((1, Z + 1, 5))
    walker[0, :, 0] = 1.2 - 1.0 * t
    walker[0, :, 1] = 0.15
    walker[0, :, 2:4] = 0.3
    return np.concatenate([walls, walker])


def _conditions(cfg: MPCConfig, h: np.ndarray) -> np.ndarray:
    return h[:, 1:] - (1.0 - cfg.beta) * h[:, :-1]


def test_static_obstacles_are_the_ones_that_stand_still_over_the_horizon():
    cfg = MPCConfig(static_motion=0.1)
    obs = _corridor()
    np.testing.assert_array_equal(cfg.static_obstacles(obs), [True, True, False])
    creeping = obs[2:].copy()
    creeping[0, :, 0] = 1.2 - 0.004 * np.arange(Z + 1)  # 8 cm over the horizon
    assert cfg.static_obstacles(creeping)[0]
    assert cfg.static_obstacles(np.zeros((0, Z + 1, 5))).shape == (0,)
    # a wall whose centre slides along it (more of it in view) stands still; across, it moves
    sliding = obs[:1].copy()
    sliding[0, :, 0] += 0.5 * np.arange(Z + 1)
    assert cfg.static_obstacles(sliding)[0]
    sliding[0, :, 1] += 0.01 * np.arange(Z + 1)
    assert not cfg.static_obstacles(sliding)[0]
    # a walker walking along its own (slightly longer) axis moves
    walker = obs[2:].copy()
    walker[0, :, 2] = 0.35
    assert not cfg.static_obstacles(walker)[0]


def test_a_walkers_slack_leaves_the_walls_barrier_in_force():
    obs = _corridor()
    results = {}
    for kinds in ("static_moving", "shared"):
        # the floor under the walls' barriers off: this is the slack classes' own effect
        cfg = MPCConfig(
            cbf="robot", slack_classes=kinds, Q=0.0, Q_terminal=0.0, contact_floor="none"
        )
        sol = FCMPC(cfg).solve(np.zeros(3), np.array([0.4, 0.0, 0.0]), None, obs)
        assert sol.status == "solved"
        cond = _conditions(cfg, sol.h_robot)
        results[kinds] = (cond[:2].min(), cond[2].min(), sol.states[:, 1].min())
    walls, walker, _ = results["static_moving"]
    shared_walls, shared_walker, _ = results["shared"]
    # the walker's barrier gives way in both; with one slack for all, the walls' goes with it
    assert walker < -0.03 and shared_walker < -0.03
    assert shared_walls < -0.02
    # with a slack per kind the walls hold but for what a hundredfold price still buys
    assert walls > -2e-3
    assert walls > shared_walls + 0.02


def test_the_users_rows_take_their_own_kinds_of_slack():
    # solved to convergence: from rest, the coupled headings' SQP reaches this plan in about 20
    # passes and 10 000 OSQP iterations, twice the cold budget (the default budget ends 3 mm
    # short, on its best iterate)
    converged = dict(sqp_cold_passes=40, sqp_cold_iteration_budget=20000, osqp_max_iter=4000)
    cfg = MPCConfig(slack_classes="static_moving", Q=0.0, Q_terminal=0.0, **converged)
    sol = FCMPC(cfg).solve(np.zeros(3), np.array([0.4, 0.0, 0.0]), None, _corridor())
    assert sol.status == "solved"
    for h in (sol.h_robot, sol.h_user):
        assert _conditions(cfg, h)[:2].min() > -2e-3


def test_evaluate_prices_each_kind_of_slack_and_reports_the_largest():
    """The exact evaluation's slack blocks are the smallest slack of each kind meeting the
    exact conditions, priced by kind; the reported (2, Z) slack is the larger of the kinds."""
    cfg = MPCConfig(cbf="robot", slack_classes="static_moving", Q=0.0, Q_terminal=0.0)
    weights = PlanCost(cfg)
    obs = _corridor()
    inputs = np.tile([0.2, -0.25, 0.0], (Z, 1))  # drives into the right-hand wall
    plan = evaluate(
        cfg, weights, np.zeros(3), inputs, obs, 0.0, np.zeros(3), np.zeros((Z + 1, 3)), np.zeros(3)
    )
    cond = plan.conditions[0]
    moving = np.maximum(-cond[2], 0.0)
    static = np.maximum(-cond[:2].min(axis=0), 0.0)
    np.testing.assert_allclose(plan.slack_blocks, np.stack([moving, static]), atol=1e-12)
    np.testing.assert_allclose(plan.slack[0], np.maximum(moving, static), atol=1e-12)
    assert static.max() > 0.05
    expected = cfg.kappa_robot * (moving**2).sum() + 100.0 * cfg.kappa_robot * (static**2).sum()
    assert plan.cost - plan.tracking == pytest.approx(expected, rel=1e-12)
