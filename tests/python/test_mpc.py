"""FCMPC as a QP: an independent least-squares reference, the fixed pattern, obstacle selection,
fallbacks, limits and bad input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexguide.planning.cbf import cbf_robot, cbf_user
from hexguide.planning.mpc import FCMPC, MPCConfig, rollout

Z = 10


def _fc_least_squares(cfg: MPCConfig, v_tgt, u_prev):
    """min sum ||u_k - mu^k v||_R^2 + ||u_k - u_{k-1}||_S^2 as a stacked least-squares problem."""
    z = cfg.horizon
    r_half = np.linalg.cholesky(np.asarray(cfg.R) + 1e-300 * np.eye(3)).T
    s_half = np.linalg.cholesky(np.asarray(cfg.S)).T
    rows, rhs = [], []
    for k in range(z):
        block = np.zeros((3, 3 * z))
        block[:, 3 * k : 3 * k + 3] = r_half
        rows.append(block)
        rhs.append(r_half @ (cfg.mu**k * v_tgt))
        block = np.zeros((3, 3 * z))
        block[:, 3 * k : 3 * k + 3] = s_half
        if k:
            block[:, 3 * k - 3 : 3 * k] = -s_half
            rhs.append(np.zeros(3))
        else:
            rhs.append(s_half @ u_prev)
        rows.append(block)
    sol, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    return sol.reshape(z, 3)


def test_force_compliance_only_equals_least_squares():
    cfg = MPCConfig.for_functions(
        fc=True,
        gn=False,
        oa=False,
        horizon=Z,
        R=[2.0, 1.0, 0.5],
        S=[0.3, 0.2, 0.1],
        v_max=5.0,
        w_max=5.0,
        osqp_eps_abs=1e-9,
        osqp_eps_rel=1e-9,
        osqp_max_iter=20000,
    )
    mpc = FCMPC(cfg)
    v_tgt = np.array([0.4, -0.2, 0.3])
    u_prev = np.array([0.1, 0.05, -0.2])
    sol = mpc.solve([1.0, -2.0, 0.7], v_tgt, None, None, u_prev=u_prev)
    assert sol.status == "solved"
    np.testing.assert_allclose(sol.inputs, _fc_least_squares(cfg, v_tgt, u_prev), atol=1e-6)
    np.testing.assert_allclose(sol.states, rollout(np.array([1.0, -2.0, 0.7]), sol.inputs, cfg.dt))


def test_table_two_switches():
    fc = MPCConfig.for_functions(fc=True, gn=False, oa=False)
    assert not np.any(np.asarray(fc.Q)) and not np.any(np.asarray(fc.Q_terminal))
    assert fc.cbf == "none" and np.any(np.asarray(fc.R))
    gn = MPCConfig.for_functions(fc=False, gn=True, oa=True)
    assert not np.any(np.asarray(gn.R)) and gn.cbf == "robot_user"
    with pytest.raises(ValueError, match="reference"):
        FCMPC(gn).solve([0, 0, 0], [0, 0, 0], None)


def test_sparsity_pattern_is_set_up_once():
    cfg = MPCConfig(horizon=Z, m_max=4, a_max=1.0, alpha_max=2.0)
    mpc = FCMPC(cfg)
    solver = mpc._solver

    def forbidden(*args, **kwargs):
        raise AssertionError("OSQP set up again")

    solver.setup = forbidden
    rng = np.random.default_rng(0)
    ref = np.zeros((Z + 1, 3))
    ref[:, 0] = 0.04 * np.arange(Z + 1)
    for m in (0, 2, 4, 7, 1, 0):
        obs = np.concatenate(
            [rng.uniform(1.0, 3.0, (m, 2)), np.full((m, 2), 0.3), np.zeros((m, 1))], axis=1
        )
        sol = mpc.solve([0, 0, 0], [0.3, 0, 0], ref, obs)
        assert sol.status == "solved"
        assert sol.dropped_obstacles == max(0, m - 4)
        assert mpc._solver is solver


def test_more_obstacles_than_m_max_keeps_the_nearest():
    cfg = MPCConfig(horizon=Z, m_max=3, cbf="robot")
    mpc = FCMPC(cfg)
    distances = np.array([5.0, 1.2, 3.0, 0.9, 4.0, 2.0])
    obs = np.stack([distances, np.zeros(6), np.full(6, 0.3), np.full(6, 0.3), np.zeros(6)], axis=1)
    sol = mpc.solve([0, 0, 0], [0, 0, 0], None if not cfg.gn_on else np.zeros((Z + 1, 3)), obs)
    assert sol.dropped_obstacles == 3
    assert sorted(sol.kept_obstacles.tolist()) == [1, 3, 5]
    assert sol.h_robot.shape == (6, Z + 1)  # h is reported for every obstacle given


def test_short_reference_holds_its_last_row():
    cfg = MPCConfig(horizon=Z, cbf="none")
    short = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.1, 0.02, 0.1]])
    a = FCMPC(cfg).solve([0, 0, 0], [0.2, 0, 0], short)
    full = np.concatenate([short, np.repeat(short[-1:], Z + 1 - 3, axis=0)])
    b = FCMPC(cfg).solve([0, 0, 0], [0.2, 0, 0], full)
    assert a.reference_padded and not b.reference_padded
    np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-9)


def test_hard_infeasible_falls_back_to_a_smooth_stop():
    cfg = MPCConfig(horizon=Z, cbf="robot_user", cbf_constraint="hard", a_max=1.0, alpha_max=2.0)
    mpc = FCMPC(cfg)
    t = np.arange(Z + 1) * cfg.dt
    obs = np.zeros((4, Z + 1, 5))
    for j, ang in enumerate(np.arange(4) * math.pi / 2):
        # four obstacles closing in on the robot at 3 m/s from every side
        dist = np.maximum(1.2 - 3.0 * t, 0.0)
        obs[j, :, 0] = dist * math.cos(ang)
        obs[j, :, 1] = dist * math.sin(ang)
        obs[j, :, 2:4] = 0.3
    u_prev = np.array([0.5, 0.0, 0.0])
    sol = mpc.solve([0, 0, 0], [0.5, 0, 0], np.zeros((Z + 1, 3)), obs, u_prev=u_prev)
    assert sol.fallback and sol.status == "fallback_stop" and sol.found_by == "fallback_stop"
    # the restoration ran and found no plan within the tolerance: a real infeasibility
    assert "elastic restoration" in sol.fallback_reason
    assert "breaks an exact barrier" in sol.fallback_reason
    assert np.all(np.isfinite(sol.inputs))
    # decelerates at a_max from u_prev, never beyond the limits
    np.testing.assert_allclose(
        sol.inputs[:, 0], np.maximum(0.5 - 0.1 * np.arange(1, Z + 1), 0), atol=1e-12
    )
    du = np.diff(np.concatenate([u_prev[None], sol.inputs]), axis=0)
    assert np.all(np.abs(du[:, :2]) <= 0.1 + 1e-12)


def test_solver_failure_keeps_the_shifted_plan_when_it_is_still_valid():
    cfg = MPCConfig(horizon=Z, cbf="robot", m_max=2)
    mpc = FCMPC(cfg)
    ref = np.zeros((Z + 1, 3))
    ref[:, 0] = 0.03 * np.arange(Z + 1)
    obs = np.array([[3.0, 2.0, 0.3, 0.2, 0.0]])
    first = mpc.solve([0, 0, 0], [0.3, 0, 0], ref, obs)
    assert first.status == "solved"
    # an iteration cap of 1 makes OSQP stop unsolved: the shifted plan is returned instead
    starved = FCMPC(replace(cfg, osqp_max_iter=1))
    starved._plan = first.inputs.copy()
    starved._last_command = first.command.copy()
    state = first.states[1]
    sol = starved.solve(state, [0.3, 0, 0], ref, obs)
    assert sol.status == "fallback_shifted" and sol.fallback
    np.testing.assert_allclose(sol.inputs[:-1], first.inputs[1:])


@settings(max_examples=25, deadline=None)
@given(
    st.integers(0, 10_000),
    st.sampled_from(["robot", "robot_user"]),
    st.sampled_from(["soft", "hard"]),
)
def test_commands_are_finite_and_within_limits(seed, cbf, constraint):
    rng = np.random.default_rng(seed)
    cfg = MPCConfig(
        horizon=Z,
        cbf=cbf,
        cbf_constraint=constraint,
        m_max=5,
        a_max=0.8,
        alpha_max=1.5,
        v_max=0.5,
        w_max=0.8,
    )
    mpc = FCMPC(cfg)
    x = np.array([0.0, 0.0, rng.uniform(-3, 3)])
    m = int(rng.integers(0, 8))
    obs = np.concatenate(
        [rng.uniform(-2, 2, (m, 2)), rng.uniform(0.1, 0.8, (m, 2)), rng.uniform(-1.5, 1.5, (m, 1))],
        axis=1,
    )
    obs[:, 2:4] = np.sort(obs[:, 2:4], axis=1)[:, ::-1]
    ref = rng.uniform(-1, 1, (Z + 1, 3))
    prev = np.zeros(3)
    for _ in range(4):
        v_tgt = rng.uniform(-2, 2, 3)  # beyond the bounds on purpose
        sol = mpc.solve(x, v_tgt, ref, obs)
        u = sol.command
        assert np.all(np.isfinite(sol.inputs)) and np.all(np.isfinite(sol.states))
        assert np.all(np.abs(sol.inputs) <= cfg.input_bounds() + 1e-12)
        assert np.all(np.abs(u - prev) <= cfg.accel_bounds() * cfg.dt + 1e-9)
        prev = u
        x = sol.states[1]


def test_bad_input_is_rejected_with_the_argument_named():
    cfg = MPCConfig(horizon=Z)
    mpc = FCMPC(cfg)
    ref = np.zeros((Z + 1, 3))
    obs = np.tile([2.0, 0.0, 0.3, 0.2, 0.0], (1, Z + 1, 1))
    with pytest.raises(ValueError, match="state"):
        mpc.solve([0, np.nan, 0], [0, 0, 0], ref, obs)
    with pytest.raises(ValueError, match="v_tgt"):
        mpc.solve([0, 0, 0], [np.inf, 0, 0], ref, obs)
    with pytest.raises(ValueError, match="reference"):
        mpc.solve([0, 0, 0], [0, 0, 0], np.full((Z + 1, 3), np.nan), obs)
    with pytest.raises(ValueError, match="reference"):
        mpc.solve([0, 0, 0], [0, 0, 0], np.zeros((Z + 1, 2)), obs)
    bad = obs.copy()
    bad[0, 3, 1] = np.nan
    with pytest.raises(ValueError, match="obstacles"):
        mpc.solve([0, 0, 0], [0, 0, 0], ref, bad)
    with pytest.raises(ValueError, match="obstacles"):
        mpc.solve([0, 0, 0], [0, 0, 0], ref, np.zeros((1, Z, 5)))
    with pytest.raises(ValueError, match="obstacles"):
        mpc.solve([0, 0, 0], [0, 0, 0], ref, obs * [1, 1, 0, 1, 1])
    with pytest.raises(ValueError, match="state"):
        mpc.solve([0, 0], [0, 0, 0], ref, obs)
    with pytest.raises(ValueError, match="cane_angle"):
        mpc.solve([0, 0, 0], [0, 0, 0], ref, obs, cane_angle=float("nan"))
    # the planner still works after rejected calls
    assert mpc.solve([0, 0, 0], [0.2, 0, 0], ref, obs).status == "solved"


def test_config_validation():
    with pytest.raises(ValueError, match="mu"):
        MPCConfig(mu=1.0)
    with pytest.raises(ValueError, match="beta"):
        MPCConfig(beta=0.0)
    with pytest.raises(ValueError, match="cbf"):
        MPCConfig(cbf="user")
    with pytest.raises(ValueError, match="cbf_constraint"):
        MPCConfig(cbf_constraint="medium")
    with pytest.raises(ValueError, match="R"):
        MPCConfig(R=[[1, 2, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ValueError, match="Q"):
        MPCConfig(Q=-1.0)
    with pytest.raises(TypeError, match="horizon"):
        MPCConfig(horizon=2.5)
    with pytest.raises(ValueError, match="a_max"):
        MPCConfig(a_max=0.0)
    with pytest.raises(TypeError, match="config"):
        FCMPC({"horizon": 3})


@pytest.mark.parametrize("model", ["trailer", "rigid"])
def test_cane_angle_moves_the_user_barrier(model):
    cfg = MPCConfig(horizon=Z, cbf="robot_user", user_model=model)
    obs = np.array([[-0.9, -0.9, 0.3, 0.3, 0.0]])  # where the user is when the cane points left
    straight = FCMPC(cfg).solve([0, 0, 0], [0, 0, 0], np.zeros((Z + 1, 3)), obs)
    angled = FCMPC(cfg).solve(
        [0, 0, 0], [0, 0, 0], np.zeros((Z + 1, 3)), obs, cane_angle=math.pi / 4
    )
    # the rigid cane pivots at the centre; the trailer's at the hinge 0.3 m behind it
    pivot, cane = (0.0, 0.9) if model == "rigid" else (0.3, 0.6)
    user = np.array([-pivot - cane * math.cos(math.pi / 4), -cane * math.sin(math.pi / 4)])
    np.testing.assert_allclose(angled.user[0], user)
    assert angled.h_user[0, 0] < straight.h_user[0, 0]
    h, _ = cbf_robot(np.array([*user, 0.0]), obs[0], cfg.d_safe_user)
    assert angled.h_user[0, 0] == pytest.approx(float(h))


def test_every_barrier_of_a_planner_is_the_configured_one():
    """A thin diagonal ellipse above a straight route, which passes 0.27 m from it (d_safe 0.35):
    eq. 19 reads 0.13 m to spare there. The distance planner keeps the true clearance; the paper
    planner, certified on its own barrier, goes inside d_safe. Each reports its own barrier."""
    obs = np.array([[1.9, 0.95, 1.2, 0.06, 0.6]])
    z = 20
    reference = np.zeros((z + 1, 3))
    reference[:, 0] = np.arange(z + 1) * 0.06
    assert cbf_robot(reference, obs[0], 0.35, "distance")[0].min() < -0.07
    assert cbf_robot(reference, obs[0], 0.35, "paper")[0].min() > 0.13
    clearance = {}
    for barrier in ("distance", "paper"):
        cfg = MPCConfig(horizon=z, cbf="robot", cbf_constraint="hard", barrier=barrier)
        sol = FCMPC(cfg).solve([0, 0, 0], [0.6, 0, 0], reference, obs)
        assert sol.status == "solved" and not sol.fallback
        h, _ = cbf_robot(sol.states, obs[0], cfg.d_safe_robot, barrier)
        np.testing.assert_allclose(sol.h_robot[0], h, atol=1e-12)
        clearance[barrier] = float(cbf_robot(sol.states, obs[0], cfg.d_safe_robot)[0].min())
    assert clearance["distance"] >= -cfg.cbf_tolerance
    assert clearance["paper"] < -0.05


def test_in_place_updates_match_a_fresh_set_up():
    """Cycling through different obstacle counts leaves stale values in unused rows and warm
    starts from other problems; the optimum must still be the one a fresh solver finds."""
    cfg = MPCConfig(
        horizon=Z,
        m_max=5,
        cbf="robot_user",
        a_max=1.0,
        alpha_max=2.0,
        osqp_eps_abs=1e-9,
        osqp_eps_rel=1e-9,
        osqp_max_iter=50000,
    )
    rng = np.random.default_rng(7)
    ref = np.zeros((Z + 1, 3))
    ref[:, 0] = 0.04 * np.arange(Z + 1)
    used = FCMPC(cfg)
    for m in (5, 3, 0, 4, 2):
        obs = np.concatenate(
            [
                rng.uniform(0.8, 2.0, (m, 2)),
                np.full((m, 1), 0.35),
                np.full((m, 1), 0.25),
                rng.uniform(-1, 1, (m, 1)),
            ],
            axis=1,
        )
        state = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.2)])
        u_prev = rng.uniform(-0.3, 0.3, 3)
        # same linearisation point as a fresh planner (rest), but the old duals as warm start
        used._plan = None
        a = used.solve(state, [0.4, 0.1, 0.0], ref, obs, u_prev=u_prev)
        b = FCMPC(cfg).solve(state, [0.4, 0.1, 0.0], ref, obs, u_prev=u_prev)
        assert a.status == b.status == "solved"
        np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 10_000),
    st.booleans(),
    st.integers(1, 12),
    st.integers(0, 4),
    st.sampled_from(["trailer", "rigid"]),
    st.sampled_from(["held", "coupled"]),
)
def test_cbf_rows_kernel_matches_numpy(seed, user, z, m_act, model, heading):
    """The C++ kernel of the linearised eq. 20 rows against the numpy version of the same rows,
    unused slots included (stale values in the output buffers must be overwritten)."""
    from hexguide.planning.mpc.barrier import cbf_rows, cbf_rows_reference

    rng = np.random.default_rng(seed)
    cfg = MPCConfig(
        horizon=z,
        beta=rng.uniform(0.05, 1.0),
        cbf_margin=rng.uniform(0, 0.01),
        d_safe_user=0.3,
        d_safe_robot=0.3,
        user_model=model,
        user_heading=heading,
        hinge_offset=rng.uniform(0.0, 0.6),
    )
    slots = 4
    x_bar = np.cumsum(rng.normal(0, 0.1, (z + 1, 3)), axis=0)
    obs = np.concatenate(
        [
            rng.uniform(-2, 2, (m_act, z + 1, 2)),
            rng.uniform(0.1, 0.6, (m_act, z + 1, 2)),
            rng.uniform(-3, 3, (m_act, z + 1, 1)),
        ],
        axis=2,
    )
    # the trailer user's rows carry the heading variable's coefficient too
    width = (4 if cfg.heading_variables else 3) if user else 2
    phi = rng.uniform(-0.5, 0.5)
    headings = x_bar[:, 2] + rng.uniform(-1.0, 1.0, z + 1)  # nominal, whatever they are
    outs = []
    for rows in (cbf_rows, cbf_rows_reference):
        buffers = [
            rng.normal(size=slots * z * width),
            rng.normal(size=slots * (z - 1) * width),
            rng.normal(size=slots * z),
        ]
        rows(x_bar, obs, user, cfg, phi, headings, slots, *buffers)
        outs.append(buffers)
    for a, b in zip(*outs):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    lower = outs[0][2].reshape(slots, z)
    assert np.all(lower[m_act:] <= -1e29) and np.all(np.isfinite(lower[:m_act]))
    # the row is the linearisation: at x = x_bar it reads h_{k+1} - (1-beta) h_k >= margin
    if not user:
        h = cbf_robot(x_bar, obs, 0.3)[0]
    elif model == "rigid":
        h = cbf_user(x_bar, obs, 0.3, cfg.s, phi)[0]
    else:
        hinge = x_bar[:, :2] - cfg.hinge_offset * np.stack(
            [np.cos(x_bar[:, 2]), np.sin(x_bar[:, 2])], axis=1
        )
        point = hinge - cfg.cane_length * np.stack([np.cos(headings), np.sin(headings)], axis=1)
        h = cbf_robot(np.column_stack([point, x_bar[:, 2]]), obs, 0.3)[0]
    nxt = outs[0][0].reshape(slots, z, width)[:m_act]
    prv = outs[0][1].reshape(slots, z - 1, width)[:m_act]
    nominal = np.column_stack([x_bar, headings])[:, :width]
    lhs = np.einsum("mkc,kc->mk", nxt, nominal[1:])
    lhs[:, 1:] += np.einsum("mkc,kc->mk", prv, nominal[1:z])
    np.testing.assert_allclose(
        lhs - lower[:m_act], h[:, 1:] - (1 - cfg.beta) * h[:, :-1] - cfg.cbf_margin, atol=1e-10
    )
    if user and m_act and model == "trailer":
        # at fixed headings the user point moves with theta through the hinge alone:
        # the theta coefficient is the finite difference of h at fixed headings
        eps = 1e-6
        moved = x_bar.copy()
        moved[:, 2] += eps
        hinge = moved[:, :2] - cfg.hinge_offset * np.stack(
            [np.cos(moved[:, 2]), np.sin(moved[:, 2])], axis=1
        )
        point = hinge - cfg.cane_length * np.stack([np.cos(headings), np.sin(headings)], axis=1)
        h2 = cbf_robot(np.column_stack([point, moved[:, 2]]), obs, 0.3)[0]
        np.testing.assert_allclose(nxt[:, :, 2], (h2 - h)[:, 1:] / eps, atol=1e-4)
    if user and m_act and cfg.heading_variables:
        # and with the robot held, the psi coefficient is the finite difference in the headings
        turned = headings + eps
        hinge = x_bar[:, :2] - cfg.hinge_offset * np.stack(
            [np.cos(x_bar[:, 2]), np.sin(x_bar[:, 2])], axis=1
        )
        point = hinge - cfg.cane_length * np.stack([np.cos(turned), np.sin(turned)], axis=1)
        h3 = cbf_robot(np.column_stack([point, x_bar[:, 2]]), obs, 0.3)[0]
        np.testing.assert_allclose(nxt[:, :, 3], (h3 - h)[:, 1:] / eps, atol=1e-4)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 40))
def test_rollout_kernel_matches_numpy_and_the_recursion(seed, z):
    """eq. 12 step by step in plain Python, the numpy cumulative sums and the C++ kernel."""
    import hexguide.planning.mpc.kinematics as kin

    rng = np.random.default_rng(seed)
    state = rng.uniform(-5, 5, 3)
    inputs = rng.uniform(-1, 1, (z, 3))
    dt = float(rng.uniform(0.01, 0.3))
    x, y, th = state
    expected = [state.copy()]
    for vx, vy, wz in inputs:
        x += dt * (math.cos(th) * vx - math.sin(th) * vy)
        y += dt * (math.sin(th) * vx + math.cos(th) * vy)
        th += dt * wz
        expected.append(np.array([x, y, th]))
    np.testing.assert_allclose(kin.rollout_reference(state, inputs, dt), expected, atol=1e-12)
    np.testing.assert_allclose(rollout(state, inputs, dt), expected, atol=1e-12)
    np.testing.assert_allclose(
        rollout(state, inputs, dt), kin.rollout_reference(state, inputs, dt), rtol=0, atol=1e-15
    )


def test_public_osqp_wrapper_path_gives_the_same_plans():
    """The planner calls OSQP's compiled solver directly when osqp-python exposes it; the
    public `osqp.OSQP` methods are the fallback for other osqp releases and must agree."""
    cfg = MPCConfig(horizon=Z, m_max=4, cbf="robot_user")
    direct, wrapped = FCMPC(cfg), FCMPC(cfg)
    if direct._osqp._ext is None:
        pytest.skip("this osqp release exposes no compiled solver object; only one path exists")
    wrapped._osqp._ext = None
    rng = np.random.default_rng(3)
    ref = np.zeros((Z + 1, 3))
    ref[:, 0] = 0.05 * np.arange(Z + 1)
    state = np.zeros(3)
    for _ in range(15):
        obs = np.concatenate(
            [rng.uniform(0.8, 2.5, (3, 2)), np.full((3, 2), 0.3), np.zeros((3, 1))], axis=1
        )
        a = direct.solve(state, [0.3, 0.1, 0.0], ref, obs)
        b = wrapped.solve(state, [0.3, 0.1, 0.0], ref, obs)
        assert a.status == b.status == "solved"
        np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-7)
        assert a.iterations == b.iterations
        state = a.states[1]
