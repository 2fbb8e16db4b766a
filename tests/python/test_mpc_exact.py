"""Plans evaluated on the exact FC-MPC problem (hexguide.planning.mpc.exact): the C++ kernel
against the numpy reference, against hand-computed cases, and the merit it defines."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexguide.planning.cbf import cbf_robot, cbf_user, trailer_headings
from hexguide.planning.mpc import MPCConfig
from hexguide.planning.mpc.exact import PlanCost, evaluate, evaluate_reference
from hexguide.planning.mpc.kinematics import limit_inputs, rollout_reference


def _obstacles(rng: np.random.Generator, m: int, z: int) -> np.ndarray:
    return np.concatenate(
        [
            rng.uniform(-2, 2, (m, z + 1, 2)),
            rng.uniform(0.1, 0.8, (m, z + 1, 2)),
            rng.uniform(-3, 3, (m, z + 1, 1)),
        ],
        axis=2,
    )


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 10_000),
    st.integers(1, 30),
    st.integers(0, 6),
    st.sampled_from(["none", "robot", "robot_user"]),
    st.sampled_from(["soft", "hard"]),
    st.booleans(),
    st.sampled_from(["trailer", "rigid"]),
    st.sampled_from(["distance", "paper"]),
)
def test_kernel_matches_numpy(seed, z, m, cbf, constraint, with_accel, model, barrier):
    rng = np.random.default_rng(seed)
    s = rng.uniform(0.3, 1.5)
    cfg = MPCConfig(
        horizon=z,
        cbf=cbf,
        cbf_constraint=constraint,
        barrier=barrier,
        Q=rng.uniform(0, 3, 3),
        Q_terminal=np.diag(rng.uniform(0, 3, 3)) + 0.1,
        R=rng.uniform(0, 2, 3),
        S=rng.uniform(0, 2, 3),
        mu=rng.uniform(0.1, 0.99),
        beta=rng.uniform(0.05, 1.0),
        d_safe_robot=rng.uniform(0, 0.5),
        d_safe_user=rng.uniform(0, 0.5),
        s=s,
        user_model=model,
        hinge_offset=rng.uniform(0.0, 0.8 * s),
        cane_angle_max=rng.uniform(0.2, 2.0),
        d_user_robot=rng.uniform(0.0, s),
        a_max=rng.uniform(0.2, 2.0) if with_accel else None,
        alpha_max=rng.uniform(0.2, 3.0) if with_accel else None,
    )
    weights = PlanCost(cfg)
    x0 = rng.uniform(-5, 5, 3)
    inputs = rng.uniform(-1.5, 1.5, (z, 3))  # beyond the bounds on purpose
    obs = _obstacles(rng, m, z)
    phi = float(rng.uniform(-1, 1))
    v_tgt = rng.uniform(-1, 1, 3)
    reference = rng.uniform(-5, 5, (z + 1, 3))
    reference[:, 2] *= 4  # headings several turns away: the error is wrapped
    u_prev = np.clip(rng.uniform(-1, 1, 3), -cfg.input_bounds(), cfg.input_bounds())
    ours = evaluate(cfg, weights, x0, inputs, obs, phi, v_tgt, reference, u_prev)
    ref = evaluate_reference(cfg, weights, x0, inputs, obs, phi, v_tgt, reference, u_prev)
    np.testing.assert_allclose(ours.states, ref.states, rtol=0, atol=1e-12)
    assert ours.tracking == pytest.approx(ref.tracking, rel=1e-12, abs=1e-12)
    assert len(ours.conditions) == len(ref.conditions)
    for a, b in zip(ours.conditions, ref.conditions):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
    for a, b in zip(ours.h, ref.h):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.shortfall, ref.shortfall, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.headings, ref.headings, rtol=0, atol=1e-10)
    assert ours.cost == pytest.approx(ref.cost, rel=1e-10, abs=1e-12)
    assert ours.violation == pytest.approx(ref.violation, abs=1e-10)
    # the limits applied by the kernel are the numpy `limit_inputs`
    accel = cfg.accel_bounds()
    step = None if accel is None else accel * cfg.dt
    limited = evaluate(
        cfg, weights, x0, inputs, obs, phi, v_tgt, reference, u_prev, (cfg.input_bounds(), step)
    )
    expected = limit_inputs(inputs, u_prev, cfg.input_bounds(), accel, cfg.dt)
    np.testing.assert_allclose(limited.inputs, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(limited.states, rollout_reference(x0, expected, cfg.dt), atol=1e-12)
    assert np.array_equal(ours.inputs, inputs)  # unlimited: evaluated as given


@pytest.mark.parametrize("model", ["trailer", "rigid"])
def test_conditions_of_the_user_against_the_numpy_barrier(model):
    """Every obstacle at every step against the public numpy barrier functions, the trailer's
    user where the public `trailer_headings` puts it along the exact rollout."""
    rng = np.random.default_rng(4)
    z, m = 12, 3
    cfg = MPCConfig(horizon=z, cbf="robot_user", cbf_constraint="hard", beta=0.25, user_model=model)
    inputs = rng.uniform(-0.5, 0.5, (z, 3))
    obs = _obstacles(rng, m, z)
    x0 = np.array([0.3, -0.2, 0.7])
    plan = evaluate(
        cfg, PlanCost(cfg), x0, inputs, obs, 0.4, np.zeros(3), np.zeros((z + 1, 3)), np.zeros(3)
    )
    states = rollout_reference(x0, inputs, cfg.dt)
    h_r = cbf_robot(states[None], obs, cfg.d_safe_robot)[0]
    cane = np.zeros(z)
    if model == "rigid":
        h_u = cbf_user(states[None], obs, cfg.d_safe_user, cfg.s, 0.4)[0]
    else:
        psi = trailer_headings(states, cfg.hinge_offset, cfg.cane_length, 0.4)
        theta = states[:, 2]
        hinge = states[:, :2] - 0.3 * np.stack([np.cos(theta), np.sin(theta)], axis=1)
        user = hinge - 0.6 * np.stack([np.cos(psi), np.sin(psi)], axis=1)
        h_u = cbf_robot(np.column_stack([user, theta])[None], obs, cfg.d_safe_user)[0]
        angle = np.abs(np.remainder(psi[1:] - theta[1:] + math.pi, 2 * math.pi) - math.pi)
        cane = np.maximum(angle - cfg.cane_bound, 0.0)
    for h, conditions in zip((h_r, h_u), plan.conditions):
        np.testing.assert_allclose(conditions, h[:, 1:] - 0.75 * h[:, :-1], atol=1e-12)
    worst = np.maximum(
        -np.minimum((h_r[:, 1:] - 0.75 * h_r[:, :-1]).min(0), 0.0),
        np.maximum(-np.minimum((h_u[:, 1:] - 0.75 * h_u[:, :-1]).min(0), 0.0), cane),
    )
    assert plan.violation == pytest.approx(float(worst.max()), abs=1e-12)
    assert plan.violation_sum == pytest.approx(float(plan.shortfall.sum()), abs=1e-12)


def test_approaching_circle_needs_exactly_the_slack_of_eq_20():
    """A circle of radius 0.5 closing in on a resting robot at 0.4 m/s, d_safe 0.35:
    h_k = 1.15 - 0.04 k, and the condition h_{k+1} - (1 - beta) h_k = beta h_k - 0.04 falls
    below zero once h_k < 0.04 / beta, from k = 19 on for beta = 0.1."""
    z = 30
    cfg = MPCConfig(
        horizon=z, cbf="robot", cbf_constraint="soft", beta=0.1, kappa_robot=50.0, d_safe_robot=0.35
    )
    t = np.arange(z + 1) * cfg.dt
    obs = np.zeros((1, z + 1, 5))
    obs[0, :, 0] = 2.0 - 0.4 * t
    obs[0, :, 2:4] = 0.5
    plan = evaluate(
        cfg,
        PlanCost(cfg),
        np.zeros(3),
        np.zeros((z, 3)),
        obs,
        0.0,
        np.zeros(3),
        np.zeros((z + 1, 3)),
        np.zeros(3),
    )
    k = np.arange(z)
    np.testing.assert_allclose(plan.h[0][0], 1.15 - 0.04 * np.arange(z + 1), atol=1e-12)
    expected = np.maximum(0.004 * k - 0.075, 0.0)
    np.testing.assert_allclose(plan.shortfall[0], expected, atol=1e-12)
    assert np.all(plan.shortfall[0, :19] == 0.0) and plan.shortfall[0, 19] > 0.0
    np.testing.assert_allclose(plan.slack[0], expected, atol=1e-12)
    assert plan.tracking == 0.0
    assert plan.cost == pytest.approx(50.0 * float((expected**2).sum()), rel=1e-10)


def test_merit_is_the_cost_in_soft_mode_and_prices_violation_in_hard_mode():
    rng = np.random.default_rng(11)
    z = 10
    obs = _obstacles(rng, 4, z)
    obs[..., :2] *= 0.3  # close: barriers are broken
    inputs = rng.uniform(-0.5, 0.5, (z, 3))
    args = (np.zeros(3), inputs, obs, 0.0, np.zeros(3), np.zeros((z + 1, 3)), np.zeros(3))
    soft = MPCConfig(
        horizon=z, cbf="robot_user", cbf_constraint="soft", contact_floor="static_receding"
    )
    hard = MPCConfig(horizon=z, cbf="robot_user", cbf_constraint="hard")
    plan_soft = evaluate(soft, PlanCost(soft), *args)
    plan_hard = evaluate(hard, PlanCost(hard), *args)
    assert plan_hard.violation > 0.01
    np.testing.assert_allclose(plan_soft.shortfall, plan_hard.shortfall)
    kappa = np.array([[soft.kappa_robot], [soft.kappa_user]])
    assert plan_soft.cost == pytest.approx(
        plan_soft.tracking + float((kappa * plan_soft.shortfall**2).sum())
    )
    # soft mode: the cost plus the contact floor's price (these obstacles are close enough for
    # the floor to be broken), and neither hard-mode weight
    floored = soft.floor_obstacles(obs, np.zeros(2))
    below = [
        np.maximum(-depth - h[floored, 1:].min(axis=0), 0.0)
        for h, depth in zip(evaluate_reference(soft, PlanCost(soft), *args).h, soft.floor_depths())
    ]
    np.testing.assert_allclose(plan_soft.floor, below, atol=1e-9)
    assert plan_soft.floor.sum() > 0.01
    assert plan_soft.merit(123.0, 7.0) == pytest.approx(
        plan_soft.cost + soft.floor_weight * float(plan_soft.floor.sum())
    )
    assert not plan_hard.floor.any()
    assert plan_hard.cost == plan_hard.tracking
    assert plan_hard.merit(100.0, 2.0) == pytest.approx(
        plan_hard.tracking
        + 100.0 * float(plan_hard.shortfall.sum())
        + 2.0 * float((plan_hard.shortfall**2).sum())
    )
    assert plan_hard.violation == pytest.approx(float(plan_hard.shortfall.max()))
    assert math.isfinite(plan_hard.merit(100.0))
