"""The contact floor under the soft barriers (`MPCConfig.contact_floor`): no slack buys a
contact. Analytic cases on a straight wall, where the robot's clearance is its distance to a
line; the IPOPT cross-check of the floor is in test_mpc_ipopt.py."""

from __future__ import annotations

import numpy as np
import pytest

from hexguide.planning.mpc import FCMPC, MPCConfig, rollout

# a wall along y = 1.1 (its face), thin and long enough to be a line next to the robot
WALL = np.array([[0.0, 1.2, 20.0, 0.1, 0.0]])
D_SAFE = 0.45


def _config(**overrides) -> MPCConfig:
    # slack almost free, so that the soft barrier alone would let the push take the robot into
    # the wall; no route
    settings = dict(
        contact_floor="static_receding",
        cbf="robot",
        d_safe_robot=D_SAFE,
        kappa_robot=1.0,
        Q=0.0,
        Q_terminal=0.0,
    )
    settings.update(overrides)
    return MPCConfig(**settings)


def _face_distance(cfg: MPCConfig, y0: float, push: float, obstacles=WALL):
    """The robot's closest approach to the wall's face over the plan, and the plan's status."""
    sol = FCMPC(cfg).solve([0.0, y0, 0.0], [0.0, push, 0.0], None, obstacles)
    return 1.1 - float(sol.states[:, 1].max()), sol


@pytest.mark.parametrize("push", [0.3, 0.6])
def test_the_floor_stops_a_push_into_a_wall_at_the_footprint_and_margin(push):
    cfg = _config()
    closest, sol = _face_distance(cfg, 0.6, push)
    assert sol.status == "solved"
    # the floor is at robot_radius + floor_margin = 0.33 m from the face
    floor = cfg.robot_radius + cfg.floor_margin
    assert closest == pytest.approx(floor, abs=2e-3)
    # the barrier's own slack would have bought more than the floor's 0.12 m below d_safe
    free, _ = _face_distance(_config(contact_floor="none"), 0.6, push)
    assert free < floor - 0.03
    # and where the soft barrier costs enough, the floor is not what stops it
    priced, _ = _face_distance(_config(kappa_robot=1e3), 0.6, push)
    unfloored, _ = _face_distance(_config(kappa_robot=1e3, contact_floor="none"), 0.6, push)
    assert priced == pytest.approx(unfloored, abs=1e-3) and priced > floor + 0.05


def test_a_robot_below_the_floor_climbs_back_and_never_goes_deeper():
    """Started 0.25 m from the face (the floor is at 0.33 m) and still pushed at it: the QP stays
    feasible, no step of the plan is closer than the start, and the plan climbs back above the
    floor."""
    cfg = _config()
    sol = FCMPC(cfg).solve([0.0, 0.85, 0.0], [0.0, 0.4, 0.0], None, WALL)
    assert sol.status in ("solved", "solved_inaccurate") and not sol.fallback
    gap = 1.1 - sol.states[:, 1]
    assert np.all(gap[1:] >= gap[0] - 1e-3)
    assert gap[-1] >= cfg.robot_radius + cfg.floor_margin - 5e-3


def test_a_walker_coming_at_the_robot_has_no_floor_unless_asked():
    """A walker coming at the robot keeps the soft barrier the slack is there for (eq. 21);
    `contact_floor="all"` floors it too."""
    z = MPCConfig().horizon
    walker = np.zeros((1, z + 1, 5))
    walker[0, :, 0] = 0.8 - 0.5 * np.arange(z + 1) * 0.1  # coming at the robot along x
    walker[0, :, 1] = 0.0
    walker[0, :, 2:4] = 0.25
    assert not _config().floor_obstacles(walker, np.zeros(2))[0]
    for floor, expect_floor in (("static", False), ("static_receding", False), ("all", True)):
        cfg = _config(contact_floor=floor)
        assert not cfg.static_obstacles(walker)[0]
        sol = FCMPC(cfg).solve([0.0, 0.0, 0.0], [0.3, 0.0, 0.0], None, walker)
        assert sol.status in ("solved", "solved_inaccurate")
        depth = cfg.floor_depths()[0]
        if expect_floor:
            assert sol.h_robot[0, 1:].min() >= -depth - 2e-3
        else:
            assert sol.h_robot[0, 1:].min() < -depth - 0.02


def test_the_floor_is_a_soft_mode_row_and_its_settings_are_checked():
    assert MPCConfig(contact_floor="static_receding").floor_rows
    assert not MPCConfig(contact_floor="static", cbf_constraint="hard").floor_rows
    assert not MPCConfig().floor_rows
    assert MPCConfig(d_safe_robot=0.45, d_safe_user=0.45).floor_depths() == pytest.approx(
        [0.12, 0.17]
    )
    with pytest.raises(ValueError, match="contact_floor"):
        MPCConfig(contact_floor="walls")
    for name in ("robot_radius", "user_radius", "floor_margin"):
        with pytest.raises(ValueError, match=name):
            MPCConfig(**{name: -0.1})
    with pytest.raises(ValueError, match="floor_weight"):
        MPCConfig(floor_weight=0.0)


def test_the_hard_variant_needs_no_floor_and_plans_as_before():
    """Hard barriers already hold every agent at d_safe: the floor's rows are not built."""
    cfg = _config(cbf_constraint="hard")
    planner = FCMPC(cfg)
    assert not planner._sqp.layout.floor
    sol = planner.solve([0.0, 0.6, 0.0], [0.0, 0.3, 0.0], None, WALL)
    states = rollout(np.array([0.0, 0.6, 0.0]), sol.inputs, cfg.dt)
    assert 1.1 - states[:, 1].max() >= D_SAFE - 0.01


def test_a_track_drifting_away_is_floored_and_the_robot_cannot_follow_it_into_contact():
    """A post's fragment whose track drifts away (0.175 m/s) as the robot, already walking at
    0.6 m/s, closes in: by the default rule it recedes, so it has a floor, and the cheap slack
    cannot take the pushed robot into it."""
    z = MPCConfig().horizon
    drifting = np.zeros((1, z + 1, 5))
    drifting[0, :, 0] = 0.65 + 0.175 * np.arange(z + 1) * 0.1
    drifting[0, :, 2:4] = 0.2
    walking = [0.6, 0.0, 0.0]
    for floor, expect_floor in (("static_receding", True), ("static", False)):
        cfg = _config(contact_floor=floor, kappa_robot=1e-3)
        assert not cfg.static_obstacles(drifting)[0]
        assert cfg.floor_obstacles(drifting, np.zeros(2))[0] == expect_floor
        sol = FCMPC(cfg).solve([0.0, 0.0, 0.0], walking, None, drifting, u_prev=walking)
        lowest = sol.h_robot[0, 1:].min()
        if expect_floor:
            assert lowest >= -cfg.floor_depths()[0] - 2e-3
        else:
            assert lowest < -cfg.floor_depths()[0] - 0.05
    # a track that comes nearer than now by less than its jitter's tolerance still recedes
    jitter = drifting.copy()
    jitter[0, 3, 0] = drifting[0, 0, 0] - 0.04
    assert _config().floor_obstacles(jitter, np.zeros(2))[0]
    jitter[0, 3, 0] = drifting[0, 0, 0] - 0.07
    assert not _config().floor_obstacles(jitter, np.zeros(2))[0]
