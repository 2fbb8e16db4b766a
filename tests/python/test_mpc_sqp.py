"""The real-time SQP of a cycle (hexguide.planning.mpc.sqp): the exact merit check, the
iteration budget and its best iterate, hard plans certified on the exact barriers over the whole
horizon, margins sized from what the linearisation left, and the elastic restoration scored
against IPOPT on the exact NLP."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import osqp
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexguide.bench import mpc_quality
from hexguide.planning.cbf import cbf_robot, cbf_user, trailer_user_positions
from hexguide.planning.mpc import FCMPC, MPCConfig, rollout
from hexguide.planning.mpc.exact import PlanCost, evaluate
from hexguide.planning.mpc.layout import ELASTIC_CURVATURE
from hexguide.planning.mpc.sqp import MARGIN_TARGET


def _problem(seed: int, cbf: str, constraint: str, z: int):
    """One of the quality benchmark's instances (route with a bend, obstacles across the route
    and around the user) at cycle 0, with its configuration."""
    cfg = mpc_quality.real_time_config(cbf, constraint, z)
    rng = np.random.default_rng(seed)
    scene = mpc_quality.scene(rng, constraint == "hard", cfg)
    return cfg, scene, mpc_quality.problem(scene, cfg, 0, scene.start, scene.u_prev)


def _solve(planner: FCMPC, pb):
    return planner.solve(pb.state, pb.v_tgt, pb.reference, pb.obstacles, pb.cane_angle, pb.u_prev)


def _exact_worst(cfg: MPCConfig, sol, pb) -> float:
    """The worst exact eq. 20 condition of a returned plan over the whole horizon, recomputed
    with the numpy barrier functions from the world-frame states."""
    phi = 0.0 if pb.cane_angle is None else pb.cane_angle
    states = sol.states[None]
    worst = np.inf
    hs = [cbf_robot(states, pb.obstacles, cfg.d_safe_robot)[0]]
    if cfg.agents == 2 and cfg.trailer:
        # the user where the trailer puts them along the returned plan, and its cane bound
        users, angles = trailer_user_positions(sol.states, cfg.hinge_offset, cfg.cane_length, phi)
        point = np.column_stack([users, sol.states[:, 2]])[None]
        hs.append(cbf_robot(point, pb.obstacles, cfg.d_safe_user)[0])
        worst = min(worst, float(np.min(cfg.cane_bound - np.abs(angles[1:]))))
    elif cfg.agents == 2:
        hs.append(cbf_user(states, pb.obstacles, cfg.d_safe_user, cfg.s, phi)[0])
    for h in hs:
        worst = min(worst, float(np.min(h[:, 1:] - (1 - cfg.beta) * h[:, :-1])))
    return worst


def _start_merit(cfg: MPCConfig, pb, inputs) -> float:
    """The exact merit of a plan, evaluated in the planner's frame (the problem is invariant)."""
    c, s = np.cos(pb.state[2]), np.sin(pb.state[2])
    obs = pb.obstacles.copy()
    rel = obs[..., :2] - pb.state[:2]
    obs[..., 0] = c * rel[..., 0] + s * rel[..., 1]
    obs[..., 1] = c * rel[..., 1] - s * rel[..., 0]
    obs[..., 4] -= pb.state[2]
    ref = pb.reference.copy()
    rel = ref[:, :2] - pb.state[:2]
    ref[:, 0] = c * rel[:, 0] + s * rel[:, 1]
    ref[:, 1] = c * rel[:, 1] - s * rel[:, 0]
    ref[:, 2] -= pb.state[2]
    phi = 0.0 if pb.cane_angle is None else pb.cane_angle
    accel = cfg.accel_bounds()
    limits = (cfg.input_bounds(), None if accel is None else accel * cfg.dt)
    u_prev = np.clip(pb.u_prev, -cfg.input_bounds(), cfg.input_bounds())
    plan = evaluate(
        cfg, PlanCost(cfg), np.zeros(3), inputs, obs, phi, pb.v_tgt, ref, u_prev, limits
    )
    if cfg.soft:
        return plan.merit(0.0)
    return plan.merit(cfg.elastic_weight, ELASTIC_CURVATURE)


@settings(max_examples=24, deadline=None)
@given(
    st.integers(0, 10_000),
    st.sampled_from(mpc_quality.VARIANTS),
    st.sampled_from([10, 20]),
    st.integers(1, 120),
)
def test_a_cycle_never_ends_worse_than_it_started(seed, variant, z, budget):
    """Whatever the budget, the plan a cycle returns is no worse on the exact merit than the
    plan it started from (rest, for a fresh planner): the budget keeps the best iterate."""
    cfg, _, pb = _problem(seed, *variant, z)
    cfg = replace(cfg, sqp_iteration_budget=budget, sqp_cold_iteration_budget=budget)
    sol = _solve(FCMPC(cfg), pb)
    assert sol.iterations <= budget
    if sol.fallback:
        return
    # the merit in the hard mode prices only the kept obstacles: all of them here (m <= m_max)
    assert sol.dropped_obstacles == 0
    start = _start_merit(cfg, pb, np.zeros((z, 3)))
    assert _start_merit(cfg, pb, sol.inputs) <= start + 1e-9 * max(1.0, abs(start))


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from(["robot", "robot_user"]), st.sampled_from([10, 20]))
def test_hard_plans_hold_the_exact_barriers_over_the_whole_horizon(seed, cbf, z):
    cfg, scene, pb = _problem(seed, cbf, "hard", z)
    planner = FCMPC(cfg)
    state, u_prev = scene.start.copy(), scene.u_prev
    for cycle in range(4):
        pb = mpc_quality.problem(scene, cfg, cycle, state, u_prev)
        sol = _solve(planner, pb)
        if not sol.fallback:
            worst = _exact_worst(cfg, sol, pb)
            assert worst >= -cfg.cbf_tolerance
            assert sol.violation == pytest.approx(max(-worst, 0.0), abs=1e-9)
        state = rollout(pb.state, sol.command[None], cfg.dt)[1]
        u_prev = sol.command


def _pushed_at_a_post(cbf_margin: float) -> np.ndarray:
    """Exact conditions of the plan after eight cycles of a robot pushed straight at a post with
    a hard robot barrier (FC only)."""
    z = 20
    cfg = MPCConfig.for_functions(
        fc=True,
        gn=False,
        oa=True,
        horizon=z,
        cbf="robot",
        cbf_constraint="hard",
        m_max=1,
        cbf_margin=cbf_margin,
    )
    post = np.array([[1.2, 0.05, 0.3, 0.3, 0.0]])
    planner = FCMPC(cfg)
    x = np.zeros(3)
    for _ in range(8):
        sol = planner.solve(x, [0.5, 0.0, 0.0], None, post)
        assert sol.status == "solved"
        x = sol.states[1]
    h = cbf_robot(sol.states[None], post[:, None, :], cfg.d_safe_robot)[0]
    return h[0, 1:] - (1 - cfg.beta) * h[0, :-1]


def test_a_binding_hard_barrier_sits_on_its_target_not_on_a_fixed_margin():
    """The binding rows' exact conditions land just inside the set, at the sized margin's
    target; the old fixed 2 mm back-off (now an optional `cbf_margin` on top) would hold every
    binding row 2 mm inside, which costs the plan."""
    conditions = _pushed_at_a_post(0.0)
    near = conditions < 2e-4
    assert near.sum() >= 3  # the barrier binds along the horizon
    assert conditions.min() >= -MPCConfig().cbf_tolerance
    assert conditions.min() <= 10 * MARGIN_TARGET
    backed_off = _pushed_at_a_post(2e-3)
    assert backed_off.min() >= 2e-3 - 1e-4
    assert backed_off.min() <= 2e-3 + 2e-4


def test_an_unusable_hard_qp_hands_over_to_the_elastic_qp():
    """When the plain hard QP gives no usable solution (here OSQP is made to report primal
    infeasibility once), the elastic QP takes over at the same linearisation and the status says
    so."""
    cfg, _, pb = _problem(5, "robot_user", "hard", 10)
    cfg = replace(cfg, cbf_tolerance=10.0)  # the start counts as feasible: the plain QP runs
    planner = FCMPC(cfg)
    plain = planner._sqp.solver
    real = plain.solve
    calls = []

    def infeasible(x_warm, y_warm):
        calls.append(1)
        info, x, y = real(x_warm, y_warm)
        fake = SimpleNamespace(
            status="primal infeasible",
            status_val=osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE,
            iter=info.iter,
            solve_time=0.0,
            prim_res=1.0,
            obj_val=info.obj_val,
        )
        return fake, x, y

    plain.solve = infeasible
    sol = _solve(planner, pb)
    assert len(calls) == 1  # the plain QP is not tried again within the cycle
    assert not sol.fallback and sol.found_by == "elastic"
    assert sol.restoration == "hard QP: primal infeasible"
    assert sol.sqp_passes >= 2  # the plain attempt, then the elastic passes
    assert _exact_worst(cfg, sol, pb) >= -1e-3


def test_elastic_restoration_finds_the_plans_ipopt_finds():
    """Cold hard-mode instances whose starting plan (rest) breaks an exact barrier: the
    linearised hard QP is likely infeasible there, and the elastic restoration must still find
    a plan that holds every exact barrier over the horizon, at IPOPT's cost or below."""
    pytest.importorskip("casadi")
    checked = 0
    for seed in range(200):
        cfg, _, pb = _problem(seed, "robot_user", "hard", 20)
        planner = FCMPC(cfg)
        sol = _solve(planner, pb)
        if sol.found_by != "elastic":
            continue
        reference = mpc_quality.Reference(cfg).converge(pb, np.zeros((cfg.horizon, 3)))
        if reference is None:
            continue  # IPOPT from rest finds none either
        assert not sol.fallback, sol.fallback_reason
        assert _exact_worst(cfg, sol, pb) >= -cfg.cbf_tolerance
        assert sol.cost <= reference.cost * 1.05 + 1e-3
        checked += 1
        if checked == 4:
            break
    assert checked == 4
