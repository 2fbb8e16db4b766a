"""The SQP on OSQP, converged, against IPOPT on the exact nonlinear program (CasADi).

The reference NLP (hexguide/bench/_mpc_nlp.py) has the exact kinematics of eq. 12 as equality
constraints, the exact barriers of eq. 20 (the distance to the ellipse through a boundary point
it solves for, or eq. 19 in closed form), and the trailer user's heading as a function of the
whole trajectory; it shares no code with the QP."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hexguide.planning.cbf import cbf_robot, cbf_user, trailer_user_positions
from hexguide.planning.mpc import FCMPC, MPCConfig, rollout

pytest.importorskip("casadi")
from hexguide.bench._mpc_nlp import IpoptMPC

Z = 10
M = 3
INSTANCES_PER_VARIANT = 20  # x 4 variants = 80 instances, every one with obstacles


def _config(
    cbf: str, constraint: str, z: int = Z, m: int = M, barrier: str = "distance"
) -> MPCConfig:
    return MPCConfig(
        horizon=z,
        m_max=m,
        cbf=cbf,
        cbf_constraint=constraint,
        a_max=1.5,
        alpha_max=3.0,
        kappa_robot=1e2,
        kappa_user=1e3,
        sqp_passes=200,
        sqp_tol=1e-6,
        sqp_merit_tol=0.0,
        sqp_iteration_budget=10**7,
        osqp_eps_abs=1e-9,
        osqp_eps_rel=1e-9,
        osqp_max_iter=50000,
        osqp_polish=True,
        cbf_margin=0.0,  # the NLP has no back-off
        barrier=barrier,
    )


def _instance(rng: np.random.Generator, soft: bool, z: int = Z, m: int = M):
    """Robot pushed forward along a route with obstacles close enough to bind the barriers."""
    theta = rng.uniform(-0.4, 0.4)
    x0 = np.array([0.0, 0.0, theta])
    heading = np.array([np.cos(theta), np.sin(theta)])
    normal = np.array([-heading[1], heading[0]])
    v_tgt = np.array([rng.uniform(0.3, 0.6), rng.uniform(-0.15, 0.15), rng.uniform(-0.3, 0.3)])
    u_prev = v_tgt * rng.uniform(0.3, 1.0)
    reference = np.zeros((z + 1, 3))
    reference[:, :2] = np.arange(z + 1)[:, None] * 0.05 * heading + rng.uniform(-0.2, 0.2) * normal
    reference[:, 2] = theta
    t = np.arange(z + 1) * 0.1
    obstacles = np.zeros((m, z + 1, 5))
    for j in range(m):
        a = rng.uniform(0.2, 0.5)
        b = a * rng.uniform(0.5, 1.0)
        ahead = j % 3 != 2  # every third one comes at the user from behind
        gap = rng.uniform(-0.15 if soft else 0.05, 0.5)
        along = (a + 0.35 + gap + 0.3) if ahead else -(0.9 + a + 0.3 + gap + 0.3)
        centre = along * heading + rng.uniform(-0.4, 0.4) * normal
        vel = rng.uniform(-0.3, 0.3, 2) - (0.2 * heading if ahead else -0.2 * heading)
        obstacles[j, :, 0] = centre[0] + vel[0] * t
        obstacles[j, :, 1] = centre[1] + vel[1] * t
        obstacles[j, :, 2] = a
        obstacles[j, :, 3] = b
        obstacles[j, :, 4] = rng.uniform(-1.5, 1.5)
    return x0, v_tgt, u_prev, reference, obstacles


def _violation(cfg: MPCConfig, x0, inputs, slack, obstacles, u_prev) -> float:
    """Largest violation of the exact constraints by a plan (inputs, slack (2, Z))."""
    states = rollout(x0, inputs, cfg.dt)
    worst = float(np.max(np.abs(inputs) - cfg.input_bounds()))
    du = np.diff(np.concatenate([u_prev[None], inputs]), axis=0)
    worst = max(worst, float(np.max(np.abs(du) - cfg.accel_bounds() * cfg.dt)))
    hs = [cbf_robot(states[None], obstacles, cfg.d_safe_robot, cfg.barrier)[0]]
    if cfg.agents == 2 and not cfg.trailer:
        hs.append(cbf_user(states[None], obstacles, cfg.d_safe_user, cfg.s, None, cfg.barrier)[0])
    elif cfg.agents == 2:
        # the trailer's user along the plan (cane angle 0 at the start), and its cane bound
        users, angles = trailer_user_positions(states, cfg.hinge_offset, cfg.cane_length)
        point = np.column_stack([users, states[:, 2]])[None]
        hs.append(cbf_robot(point, obstacles, cfg.d_safe_user, cfg.barrier)[0])
        worst = max(worst, float(np.max(np.abs(angles[1:]) - cfg.cane_bound - slack[1])))
    for i, h in enumerate(hs):
        rows = h[:, 1:] - (1 - cfg.beta) * h[:, :-1] + slack[i][None, :]
        worst = max(worst, float(np.max(-rows)))
        if cfg.floor_rows:
            # the contact floor, hard, on the floored obstacles
            floored = cfg.floor_obstacles(obstacles, x0[:2])
            if floored.any():
                below = -cfg.floor_depths()[i] - h[floored, 1:]
                worst = max(worst, float(np.max(below)))
    worst = max(worst, float(np.max(-slack)))
    return worst


def _below_floor(cfg: MPCConfig, x0, obstacles) -> bool:
    """Whether an agent starts below the contact floor of an obstacle."""
    state = x0[None, None, :]
    h = [cbf_robot(state, obstacles[:, :1], cfg.d_safe_robot, cfg.barrier)[0]]
    if cfg.agents == 2:
        users, _ = trailer_user_positions(x0[None], cfg.hinge_offset, cfg.cane_length)
        point = np.column_stack([users, x0[None, 2]])[None]
        h.append(cbf_robot(point, obstacles[:, :1], cfg.d_safe_user, cfg.barrier)[0])
    return any(float(v.min()) < -depth for v, depth in zip(h, cfg.floor_depths()))


@pytest.mark.parametrize(
    "cbf,constraint,z,m,count,model,barrier",
    [
        ("robot", "hard", Z, M, INSTANCES_PER_VARIANT, "trailer", "distance"),
        ("robot", "soft", Z, M, INSTANCES_PER_VARIANT, "trailer", "distance"),
        ("robot_user", "hard", Z, M, INSTANCES_PER_VARIANT, "trailer", "distance"),
        ("robot_user", "soft", Z, M, INSTANCES_PER_VARIANT, "trailer", "distance"),
        # the real-time horizon, more obstacles
        ("robot_user", "soft", 20, 6, 8, "trailer", "distance"),
        # the trailer's headings as QP variables: the SQP's fixed point is the NLP's
        ("robot_user", "hard", Z, M, INSTANCES_PER_VARIANT, "coupled", "distance"),
        ("robot_user", "soft", Z, M, INSTANCES_PER_VARIANT, "coupled", "distance"),
        # a slack per kind of obstacle (static, moving)
        ("robot", "soft", Z, M, INSTANCES_PER_VARIANT, "kinds", "distance"),
        ("robot_user", "soft", Z, M, INSTANCES_PER_VARIANT, "kinds", "distance"),
        # the contact floor under every obstacle's barrier, cheap slack so that it binds
        ("robot", "soft", Z, M, INSTANCES_PER_VARIANT, "floor", "distance"),
        ("robot_user", "soft", Z, M, INSTANCES_PER_VARIANT, "floor", "distance"),
        ("robot_user", "hard", Z, M, INSTANCES_PER_VARIANT, "rigid", "distance"),
        ("robot_user", "soft", Z, M, INSTANCES_PER_VARIANT, "rigid", "distance"),
        # the paper's formulation: eq. 19 on the rigid cane
        ("robot", "hard", Z, M, INSTANCES_PER_VARIANT, "rigid", "paper"),
        ("robot_user", "soft", Z, M, INSTANCES_PER_VARIANT, "rigid", "paper"),
    ],
)
def test_sqp_matches_ipopt(
    cbf: str, constraint: str, z: int, m: int, count: int, model: str, barrier: str
) -> None:
    """The converged SQP against IPOPT: feasible on the exact problem, and within 1 % of
    IPOPT's cost. The trailer user's SQP holds the user's headings within each linearisation,
    so its fixed point need not be the NLP's: with the user's barrier it may miss the 1 % on two
    instances of each set (1, 1 and 2 did when measured; docs/mpc.md, "Held headings"). The
    coupled trailer ("coupled": the headings are QP variables) must match on every one.
    "kinds" is the held trailer with a slack per kind of obstacle; "floor" the held trailer
    with the contact floor under every obstacle and slack cheap enough to reach it (it must
    bind in a third of the instances)."""
    heading = "coupled" if model == "coupled" else "held"
    cfg = replace(
        _config(cbf, constraint, z, m, barrier),
        user_model="rigid" if model == "rigid" else "trailer",
        user_heading=heading,
        slack_classes="static_moving" if model == "kinds" else "shared",
    )
    if model == "floor":
        cfg = replace(cfg, contact_floor="all", kappa_robot=1.0, kappa_user=10.0)
    misses = 0
    reference_solver = IpoptMPC(cfg, m)
    rng = np.random.default_rng({"robot": 11, "robot_user": 23}[cbf] + len(constraint) + z)
    soft = constraint == "soft"
    compared = 0
    active = 0
    floor_active = 0
    attempts = 0
    while compared < count:
        attempts += 1
        assert attempts < 3 * count, "too many instances IPOPT could not solve"
        x0, v_tgt, u_prev, reference, obstacles = _instance(rng, soft, z, m)
        if model == "floor" and _below_floor(cfg, x0, obstacles):
            continue  # the planner holds an agent below the floor no deeper (docs/mpc.md)
        u_ip, _, d_ip, cost_ip, ok = reference_solver.solve(x0, v_tgt, reference, obstacles, u_prev)
        if not ok:
            continue  # hard instances can be infeasible for the exact NLP too
        mpc = FCMPC(cfg)
        sol = mpc.solve(x0, v_tgt, reference, obstacles, u_prev=u_prev)
        assert sol.status == "solved", sol.fallback_reason
        assert sol.sqp_passes < cfg.sqp_passes, "SQP did not converge"
        slack_ip = np.zeros((2, z))
        if soft:
            # the largest of each agent's slack kinds relaxes every one of its rows enough
            blocks = d_ip.reshape(-1, cfg.agents, z)
            slack_ip[: cfg.agents] = blocks.max(axis=0)
        assert _violation(cfg, x0, u_ip, slack_ip, obstacles, u_prev) < 1e-6
        assert _violation(cfg, x0, sol.inputs, sol.slack, obstacles, u_prev) < 1e-3
        if cfg.agents == 2 and cfg.trailer and heading == "held":
            misses += int(abs(sol.cost - cost_ip) > 0.01 * cost_ip)
        else:
            assert abs(sol.cost - cost_ip) <= 0.01 * cost_ip, (sol.cost, cost_ip)
        states = rollout(x0, sol.inputs, cfg.dt)
        h = cbf_robot(states[None], obstacles, cfg.d_safe_robot, cfg.barrier)[0]
        rows = h[:, 1:] - (1 - cfg.beta) * h[:, :-1] + sol.slack[0][None, :]
        active += int(np.min(rows) < 1e-4)
        floor_active += int(np.min(h[:, 1:]) < -cfg.floor_depths()[0] + 1e-4)
        compared += 1
    # the instances must exercise the barriers, not just the tracking costs
    assert active >= count // 3
    if model == "floor":
        assert floor_active >= count // 3, floor_active
    assert misses <= 2, misses
