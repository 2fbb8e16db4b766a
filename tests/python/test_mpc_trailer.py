"""The planner's trailer model of the user: its prediction against analytic cases and an ODE
solver, kernel against numpy, and the cane angle bound and the robot-user distance on the exact
trailer rollout of the planner's plans."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from hexguide import _core
from hexguide.planning.cbf import trailer_headings
from hexguide.planning.mpc import FCMPC, MPCConfig
from hexguide.planning.mpc.barrier import barrier, user_headings, user_positions
from hexguide.planning.mpc.kinematics import rollout_reference
from hexguide.planning.mpc.layout import QPLayout


def _users(states, psi, o, length):
    theta = states[:, 2]
    hinge = states[:, :2] - o * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return hinge - length * np.stack([np.cos(psi), np.sin(psi)], axis=1)


def _wrap(a):
    return np.remainder(a + math.pi, 2 * math.pi) - math.pi


@pytest.mark.parametrize("speed", [0.5, -0.5])
@pytest.mark.parametrize("heading", [0.0, 2.0])
def test_straight_line_keeps_the_heading(speed, heading):
    """Driving straight along the cane, forwards or backing up, the cane stays straight (backing
    up is the unstable equilibrium, held exactly)."""
    inputs = np.tile([speed, 0.0, 0.0], (30, 1))
    states = rollout_reference(np.array([1.0, -2.0, heading]), inputs, 0.1)
    for psi in (
        trailer_headings(states, 0.3, 0.6),
        _core.mpc_user_headings(states, heading, 0.3, 0.6),
    ):
        np.testing.assert_allclose(psi, heading, atol=1e-12)


def test_turning_in_place_on_the_hinge_leaves_the_user_where_they_are():
    """With the hinge at the centre (o = 0) a turn in place does not move the user at all; the
    rigid cane would swing them through s times the angle."""
    inputs = np.tile([0.0, 0.0, 1.0], (15, 1))
    states = rollout_reference(np.zeros(3), inputs, 0.1)
    psi = trailer_headings(states, 0.0, 0.9)
    users = _users(states, psi, 0.0, 0.9)
    np.testing.assert_allclose(users, np.tile([-0.9, 0.0], (16, 1)), atol=1e-12)
    rigid = MPCConfig(user_model="rigid")
    swung = user_positions(rigid, states, 0.0, user_headings(rigid, states, 0.0))
    assert np.hypot(*(swung[-1] - swung[0])) == pytest.approx(2 * 0.9 * math.sin(0.75))


def test_turning_in_place_behind_the_hinge_moves_the_user_less_than_the_hinge():
    """With o > 0 the hinge circles the centre; the user follows along the cane only, never
    faster than the hinge moves."""
    inputs = np.tile([0.0, 0.0, 1.0], (15, 1))
    states = rollout_reference(np.zeros(3), inputs, 0.1)
    psi = trailer_headings(states, 0.3, 0.6)
    users = _users(states, psi, 0.3, 0.6)
    steps = np.hypot(*np.diff(users, axis=0).T)
    hinge_steps = 2 * 0.3 * math.sin(0.05)  # the hinge's chord per step
    assert np.all(steps <= hinge_steps + 1e-12)
    # the cane stays the same length
    theta = states[:, 2]
    hinge = -0.3 * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    np.testing.assert_allclose(np.hypot(*(hinge - users).T), 0.6, atol=1e-12)


@pytest.mark.parametrize("o", [0.0, 0.3])
def test_steady_circle_off_tracks_to_the_trailer_radius(o):
    """On a circle of radius R the hinge runs on radius sqrt(R^2 + o^2) and the user settles on
    sqrt(R^2 + o^2 - L^2), the trailer's off-tracking."""
    radius, length, v, dt = 1.5, 0.6, 0.5, 0.005
    n = round(4 * 2 * math.pi * radius / v / dt)  # four laps
    inputs = np.tile([v, 0.0, v / radius], (n, 1))
    states = rollout_reference(np.array([0.0, -radius, 0.0]), inputs, dt)
    psi = _core.mpc_user_headings(states, 0.0, o, length)
    users = _users(states, psi, o, length)
    # the Euler rollout's circle is a little off the nominal one: measure about its own centre
    centre = states[-n // 4 :, :2].mean(axis=0)
    hinge_r = np.hypot(*(_users(states, states[:, 2], o, 0.0)[-n // 4 :] - centre).T).mean()
    user_r = np.hypot(*(users[-n // 4 :] - centre).T)
    assert hinge_r == pytest.approx(math.sqrt(radius**2 + o**2), rel=2e-3)
    np.testing.assert_allclose(user_r, math.sqrt(hinge_r**2 - length**2), rtol=2e-3)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 0.5), st.floats(0.2, 1.0))
def test_closed_form_against_an_ode_solver(seed, o, length):
    """Each step's closed form against scipy integrating d psi / d tau = (dH . n_psi) / L along
    the straight hinge segment, and the kernel against numpy."""
    rng = np.random.default_rng(seed)
    inputs = rng.uniform(-0.6, 0.6, (12, 3))
    states = rollout_reference(rng.uniform(-3, 3, 3), inputs, 0.1)
    psi0 = states[0, 2] + rng.uniform(-1.5, 1.5)
    psi = trailer_headings(states, o, length, psi0 - states[0, 2])
    np.testing.assert_allclose(_core.mpc_user_headings(states, psi0, o, length), psi, atol=1e-12)
    hinge = _users(states, states[:, 2], o, 0.0)
    for k in range(12):
        d = hinge[k + 1] - hinge[k]

        def rate(_, p, d=d):
            return [(-d[0] * math.sin(p[0]) + d[1] * math.cos(p[0])) / length]

        sol = solve_ivp(rate, (0.0, 1.0), [psi[k]], rtol=1e-11, atol=1e-12)
        assert _wrap(sol.y[0, -1] - psi[k + 1]) == pytest.approx(0.0, abs=1e-8)


def test_trailer_headings_validates():
    with pytest.raises(ValueError, match="cane_length"):
        trailer_headings(np.zeros((3, 3)), 0.3, 0.0)
    with pytest.raises(ValueError, match="hinge_offset"):
        trailer_headings(np.zeros((3, 3)), -0.1, 0.6)
    with pytest.raises(ValueError, match="states"):
        trailer_headings(np.zeros((0, 3)), 0.3, 0.6)
    with pytest.raises(ValueError, match="cane_length"):
        _core.mpc_user_headings(np.zeros((3, 3)), 0.0, 0.3, 0.0)


def test_config_cane_geometry():
    cfg = MPCConfig()
    assert cfg.cane_length == pytest.approx(0.6) and cfg.trailer
    # the robot-user distance sqrt(o^2 + L^2 + 2 o L cos phi) at the bound, or the angle limit
    o, length = 0.3, 0.6
    for d in (0.5, 0.7, 0.8, 0.85):
        bound = MPCConfig(d_user_robot=d, cane_angle_max=3.0).cane_bound
        assert math.sqrt(o * o + length * length + 2 * o * length * math.cos(bound)) == (
            pytest.approx(d)
        )
    assert MPCConfig(d_user_robot=0.5, cane_angle_max=1.0).cane_bound == 1.0
    assert MPCConfig(d_user_robot=0.95).cane_bound == 0.0
    with pytest.raises(ValueError, match="user_model"):
        MPCConfig(user_model="tow")
    with pytest.raises(ValueError, match="hinge_offset"):
        MPCConfig(hinge_offset=0.9)


def _backing_scene(model):
    """The user pushes the robot straight back towards themself with the cane already angled:
    backing up folds a trailer's cane."""
    z = 20
    cfg = MPCConfig(horizon=z, cbf="robot_user", user_model=model, Q=0.0, Q_terminal=0.0)
    obs = np.array([[8.0, 8.0, 0.3, 0.3, 0.0]])  # far away: only the cane rows act
    return cfg, dict(
        state=np.zeros(3),
        v_tgt=np.array([-0.6, 0.0, 0.0]),
        reference=np.zeros((z + 1, 3)),
        obstacles=obs,
        cane_angle=0.8,
    )


def test_plans_keep_the_cane_bound_and_the_robot_user_distance_on_the_trailer_rollout():
    """The trailer planner's plan, rolled out exactly and the user propagated independently:
    the cane angle stays within its bound and the robot's centre the configured distance from
    its user's. The rigid model's plan for the same scene folds the cane past both."""
    cfg, scene = _backing_scene("trailer")
    sol = FCMPC(cfg).solve(**scene)
    assert sol.status == "solved"
    states = sol.states
    psi = trailer_headings(states, cfg.hinge_offset, cfg.cane_length, scene["cane_angle"])
    angle = np.abs(_wrap(psi - states[:, 2]))
    users = _users(states, psi, cfg.hinge_offset, cfg.cane_length)
    np.testing.assert_allclose(sol.user, users, atol=1e-9)
    assert np.all(angle[1:] <= cfg.cane_bound + 1e-3)
    gap = np.hypot(*(states[:, :2] - users).T)
    assert np.all(gap >= cfg.d_user_robot - 1e-3)
    assert sol.inputs[:, 0].min() < -0.1  # it does back up, as far as the cane allows

    rigid_cfg, scene = _backing_scene("rigid")
    rigid = FCMPC(rigid_cfg).solve(**scene)
    psi = trailer_headings(rigid.states, cfg.hinge_offset, cfg.cane_length, scene["cane_angle"])
    assert np.abs(_wrap(psi - rigid.states[:, 2])).max() > cfg.cane_bound + 0.1
    users = _users(rigid.states, psi, cfg.hinge_offset, cfg.cane_length)
    assert np.hypot(*(rigid.states[:, :2] - users).T).min() < cfg.d_user_robot


@pytest.mark.parametrize("heading", ["held", "coupled"])
def test_coupled_rows_hold_the_plan_of_the_same_scene(heading):
    """The backing scene's plan keeps the cane bound and the robot-user distance whichever way
    the QP sees the headings."""
    cfg, scene = _backing_scene("trailer")
    cfg = replace(cfg, user_heading=heading)
    sol = FCMPC(cfg).solve(**scene)
    assert sol.status == "solved"
    psi = trailer_headings(sol.states, cfg.hinge_offset, cfg.cane_length, scene["cane_angle"])
    assert np.all(np.abs(_wrap(psi - sol.states[:, 2]))[1:] <= cfg.cane_bound + 1e-3)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_coupled_qp_rows_are_the_first_order_model_of_the_exact_problem(seed, elastic):
    """Every row of the coupled QP (dynamics, the trailer's rows, the cane rows and both agents'
    barrier rows, for points outside the obstacles), evaluated at the exact rollout of perturbed
    inputs with the trailer's exact headings, differs from the exact value by O(eps^2): the rows
    are the problem's linearisation, the trailer's included (halving eps quarters the error)."""
    rng = np.random.default_rng(seed)
    cfg = MPCConfig(
        horizon=int(rng.integers(2, 12)),
        m_max=3,
        user_heading="coupled",
        hinge_offset=rng.uniform(0.1, 0.4),
        cbf_constraint="hard" if elastic else "soft",
        contact_floor="all",
    )
    layout = QPLayout(cfg, elastic=elastic)
    assert layout.floor != elastic
    z = cfg.horizon
    x0 = np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)])
    phi = rng.uniform(-0.6, 0.6)
    u_bar = rng.uniform(-0.4, 0.4, (z, 3))
    u_bar[:, 0] += 0.3
    x_bar = rollout_reference(x0, u_bar, cfg.dt)
    psi_bar = user_headings(cfg, x_bar, phi)
    obs = np.zeros((2, z + 1, 5))
    obs[..., :2] = rng.uniform(-2.0, 2.0, (2, 1, 2))
    obs[..., 2] = rng.uniform(0.3, 0.8, (2, 1))
    obs[..., 3] = rng.uniform(0.1, 0.3, (2, 1))
    obs[..., 4] = rng.uniform(-np.pi, np.pi, (2, 1))
    # outside the ellipses the distance is smooth; inside it has a ridge along the medial axis
    for agent, d_safe in ((0, cfg.d_safe_robot), (1, cfg.d_safe_user)):
        assume(barrier(cfg, x_bar, obs, agent == 1, phi)[0].min() + d_safe > 0.05)
    ax = layout.assemble(
        x0, x_bar, u_bar, np.zeros(3), np.zeros((z + 1, 3)), obs, phi, psi_bar, np.zeros(3), None
    )
    a = layout.a_pattern.copy()
    a.data[:] = ax
    r = layout.rows
    direction = rng.normal(size=(z, 3))

    def errors(eps):
        u = u_bar + eps * direction
        x = rollout_reference(x0, u, cfg.dt)
        psi = user_headings(cfg, x, phi)
        w = np.zeros(layout.n)
        w[: 3 * z] = u.ravel()
        w[3 * z : 6 * z] = x[1:].ravel()
        w[layout.op : layout.od] = psi[1:]
        rows = a @ w - layout.lower
        out = [np.abs(rows[r["dyn"] : r["hdg"]]).max()]  # equalities: 0 when exact
        cane = rows[r["cane"] : r["cbf"]].reshape(2, z)
        angle = _wrap(psi[1:] - x[1:, 2])
        # theta - psi >= -bound and psi - theta >= -bound, as values above the bound
        out.append(np.abs(cane[0] - (cfg.cane_bound - angle)).max())
        out.append(np.abs(cane[1] - (cfg.cane_bound + angle)).max())
        cbf = rows[r["cbf"] : r["flr"]].reshape(2, layout.m, z)[:, :2]
        for agent in (0, 1):
            h = barrier(cfg, x, obs, agent == 1, phi)[0]
            exact = h[:, 1:] - (1.0 - cfg.beta) * h[:, :-1]
            out.append(np.abs(cbf[agent] - exact).max())
        if layout.floor:
            # the contact floor's rows (both obstacles stand still): h_{k+1} + depth above
            # the floor, h_{k+1} - h_bar_{k+1} below it
            floor = rows[r["flr"] :].reshape(2, layout.m, z)[:, :2]
            # rows not posed have OSQP's infinite bound
            posed = (layout.lower[r["flr"] :] > -1e29).reshape(2, layout.m, z)[:, :2]
            for agent, depth in enumerate(cfg.floor_depths()):
                h = barrier(cfg, x, obs, agent == 1, phi)[0][:, 1:]
                h_bar = barrier(cfg, x_bar, obs, agent == 1, phi)[0][:, 1:]
                exact = h - h_bar + np.maximum(h_bar + depth, 0.0)
                gap = np.abs(floor[agent] - exact)[posed[agent]]
                out.append(gap.max() if gap.size else 0.0)
        return np.array(out)

    coarse, fine = errors(2e-3), errors(1e-3)
    assert np.all(fine <= 0.3 * coarse + 1e-10), (coarse, fine)
