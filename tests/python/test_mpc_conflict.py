"""Conflicting safe sets at the real-time settings: the reproducible hard closed loops of
`hexguide bench mpc_conflict`, the per-agent obstacle selection that keeps them genuine
conflicts, and the rigid-motion invariance of the planning frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexguide.bench import mpc_conflict
from hexguide.planning.mpc import FCMPC, MPCConfig

# The share of cycles whose QPs converge to tolerance within the budget. The held headings
# reach it in nearly every cycle; the coupled ones, whose trailer linearisation the exact step
# check cuts short when the robot backs towards its user (intruders 0: 30 of 40 cycles, up to
# 9 passes each; posts with the user first: 26 of 40), spend the whole budget more often and
# then plan with their best iterate (docs/mpc.md, "The coupled headings").
CONVERGED_SHARE = {"held": 0.9, "coupled": 0.6}


@pytest.mark.parametrize("heading", sorted(CONVERGED_SHARE))
@pytest.mark.parametrize("name", sorted(mpc_conflict.SCENARIOS))
def test_conflict_cycles_plan_within_the_default_budget(name, heading):
    # the default iteration cap, budget and tolerances
    scenario = mpc_conflict.SCENARIOS[name](user_heading=heading)
    defaults = MPCConfig()
    assert scenario[0].osqp_max_iter == defaults.osqp_max_iter
    assert scenario[0].sqp_iteration_budget == defaults.sqp_iteration_budget
    log = mpc_conflict.closed_loop(scenario)
    # no cycle falls back; a cycle that used its whole budget plans with its best iterate
    assert set(log["status"]) <= {"solved", "solved_inaccurate"}
    assert log["iterations"][0] <= defaults.sqp_cold_iteration_budget  # a fresh planner's
    assert max(log["iterations"][1:]) <= defaults.sqp_iteration_budget
    # and the budget binds in few cycles: the QPs converge to tolerance in the others
    assert log["status"].count("solved") >= CONVERGED_SHARE[heading] * len(log["status"])


def test_posts_are_a_conflict_in_every_cycle():
    log = mpc_conflict.closed_loop(mpc_conflict.posts(1e2, 1e5))
    # no pose is safe for both: every cycle trades one agent's violation against the other's
    h_r, h_u = np.asarray(log["h_robot"]), np.asarray(log["h_user"])
    assert np.all(h_r + h_u < -0.4)


def test_selection_keeps_the_nearest_obstacles_of_robot_and_user():
    # a wall of posts beside the robot, one post behind the user: ranking by min(h_r, h_u) would
    # give every row to the wall and none to the user's post
    cfg = MPCConfig(horizon=10, m_max=3, cbf="robot_user", Q=0.0, Q_terminal=0.0)
    wall = np.stack(
        [np.full(9, 0.9), np.linspace(-0.4, 0.4, 9), np.full(9, 0.3), np.full(9, 0.3), np.zeros(9)],
        axis=1,
    )
    behind = np.array([[-1.9, 0.0, 0.3, 0.3, 0.0]])  # 0.7 m behind the user at (-0.9, 0)
    obs = np.concatenate([wall, behind])
    sol = FCMPC(cfg).solve([0, 0, 0], [0, 0, 0], None, obs)
    kept = set(sol.kept_obstacles.tolist())
    assert 9 in kept
    # the robot's nearest post (on its axis) is kept as well
    assert 4 in kept
    assert sol.dropped_obstacles == obs.shape[0] - 3


@pytest.mark.parametrize("angle,shift", [(0.7, (3.0, -2.0)), (-2.9, (-40.0, 15.0)), (31.0, (0, 0))])
def test_plan_is_invariant_under_rigid_motions(angle, shift):
    """Rotating and translating the world (state, reference, obstacles) rotates the plan and
    leaves the body-frame commands unchanged."""
    cfg = MPCConfig(horizon=15, m_max=3, a_max=1.0, alpha_max=2.0)
    rng = np.random.default_rng(1)
    x0 = np.array([0.3, -0.2, 0.4])
    ref = np.zeros((16, 3))
    ref[:, 0] = 0.3 + 0.05 * np.arange(16)
    ref[:, 2] = 0.4
    obs = np.concatenate(
        [rng.uniform(0.8, 2.0, (3, 2)), rng.uniform(0.2, 0.4, (3, 2)), rng.uniform(-1, 1, (3, 1))],
        axis=1,
    )
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    t = np.asarray(shift, dtype=float)

    def moved(poses):
        out = poses.copy()
        out[:, :2] = poses[:, :2] @ rot.T + t
        out[:, 2] += angle
        return out

    obs_moved = obs.copy()
    obs_moved[:, :2] = obs[:, :2] @ rot.T + t
    obs_moved[:, 4] += angle
    push = np.array([0.2, 0.1, 0.0])
    a = FCMPC(cfg).solve(x0, push, ref, obs)
    b = FCMPC(cfg).solve(moved(x0[None])[0], push, moved(ref), obs_moved)
    assert a.status == b.status == "solved"
    np.testing.assert_allclose(b.inputs, a.inputs, atol=1e-6)
    np.testing.assert_allclose(b.states, moved(a.states), atol=1e-6)
    np.testing.assert_allclose(b.user, a.user @ rot.T + t, atol=1e-6)
    np.testing.assert_allclose(b.h_user, a.h_user, atol=1e-9)
