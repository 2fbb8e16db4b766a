"""The exact (nonlinear) FC-MPC problem evaluated on a plan: the discrete barrier conditions of
eq. 20 over the whole horizon, the slack they need, the eq. 22 cost and the merit the SQP's step
check compares plans by. Everything here is evaluated on the exact rollout (eq. 12) of the inputs,
never on a linearisation. `evaluate` runs on the C++ kernel `_core.mpc_evaluate`;
`evaluate_reference` is the same in numpy, the reference the kernel is tested against."""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..._core import mpc_evaluate
from ..cbf import _robot_cbf, _user_cbf
from .barrier import barrier, user_headings_reference, user_point
from .config import MPCConfig
from .kinematics import rollout_reference, wrap

__all__ = [
    "ExactPlan",
    "PlanCost",
    "barrier_conditions",
    "barrier_values",
    "cane_shortfall",
    "evaluate",
    "evaluate_reference",
    "floor_shortfall",
]


def barrier_values(
    cfg: MPCConfig,
    states: NDArray[np.float64],
    obs: NDArray[np.float64],
    phi: float,
    agents: Optional[int] = None,
) -> List[NDArray[np.float64]]:
    """Per agent (robot, then user; the configuration's agents unless given), the exact
    barrier h of every obstacle along the states (the user where the user model puts it along
    them), shape (m, Z+1)."""
    return [
        barrier(cfg, states, obs, agent == 1, phi)[0]
        for agent in range(cfg.agents if agents is None else agents)
    ]


def cane_shortfall(
    cfg: MPCConfig, states: NDArray[np.float64], headings: NDArray[np.float64]
) -> NDArray[np.float64]:
    """How far |wrap(psi_k - theta_k)| exceeds the trailer's cane bound at k = 1..Z (0 where it
    holds), shape (Z,)."""
    angle = wrap(headings[1:] - states[1:, 2])
    return np.maximum(np.abs(angle) - cfg.cane_bound, 0.0)


def floor_shortfall(
    weights: PlanCost,
    h: List[NDArray[np.float64]],
    obs: NDArray[np.float64],
    states: NDArray[np.float64],
) -> NDArray[np.float64]:
    """(2, Z): per agent and step k = 1..Z, how far the worst floored obstacle's h is below the
    contact floor `-depth` (0 where the floor holds). Without the floor's rows or a floored
    obstacle it is `weights.no_slack`, the shared read-only zeros (the default hot path)."""
    cfg = weights.config
    if not cfg.floor_rows or obs.shape[0] == 0:
        return weights.no_slack
    floored = cfg.floor_obstacles(obs, states[0, :2])
    if not floored.any():
        return weights.no_slack
    out = np.zeros((2, cfg.horizon))
    for agent, (values, depth) in enumerate(zip(h, cfg.floor_depths())):
        np.maximum(-depth - values[floored, 1:].min(axis=0), 0.0, out=out[agent])
    return out


def barrier_conditions(cfg: MPCConfig, h: NDArray[np.float64]) -> NDArray[np.float64]:
    """`h(x_{k+1}) - (1 - beta) h(x_k)` for k = 0..Z-1 from h (m, Z+1): non-negative where the
    exact eq. 20 holds without slack."""
    return h[:, 1:] - (1.0 - cfg.beta) * h[:, :-1]


class PlanCost:
    """The eq. 22 cost of a configuration's weights, evaluated on exact plans."""

    def __init__(self, cfg: MPCConfig) -> None:
        self.config = cfg
        self.qm = np.asarray(cfg.Q)
        self.qt = np.asarray(cfg.Q_terminal)
        self.rm = np.asarray(cfg.R)
        self.sm = np.asarray(cfg.S)
        self.mu_pow = cfg.mu ** np.arange(cfg.horizon)
        self.kappa = np.array([cfg.kappa_robot, cfg.kappa_user])
        self.stacked = np.ascontiguousarray(np.stack([self.qm, self.qt, self.rm, self.sm]))
        # the slack weights of the agents that have soft barriers (0 for the others)
        agents = cfg.agents if cfg.soft else 0
        self.kappa_slack = (
            cfg.kappa_robot if agents >= 1 else 0.0,
            cfg.kappa_user if agents == 2 else 0.0,
        )
        self.block_weights = cfg.slack_weights() if cfg.agents else np.zeros(0)
        self.no_slack = np.zeros((2, cfg.horizon))
        self.no_slack.flags.writeable = False
        self.floor_weight = cfg.floor_weight if cfg.floor_rows else 0.0

    def no_barrier(self, count: int) -> List[NDArray[np.float64]]:
        """Barrier values for a configuration's agents when there is nothing to evaluate."""
        return [np.zeros((count, self.config.horizon + 1)) for _ in range(self.config.agents)]

    def tracking(
        self,
        states: NDArray[np.float64],
        inputs: NDArray[np.float64],
        v_tgt: NDArray[np.float64],
        reference: NDArray[np.float64],
        u_prev: NDArray[np.float64],
    ) -> float:
        """Route tracking, force compliance and smoothness: every term but the slack's."""
        err = states[1:] - reference[1:]
        err[:, 2] = wrap(err[:, 2])
        fc = inputs - self.mu_pow[:, None] * v_tgt[None, :]
        du = np.empty_like(inputs)
        du[0] = inputs[0] - u_prev
        np.subtract(inputs[1:], inputs[:-1], out=du[1:])
        total = float(((err[:-1] @ self.qm) * err[:-1]).sum()) + float(err[-1] @ self.qt @ err[-1])
        return total + float(((fc @ self.rm) * fc).sum()) + float(((du @ self.sm) * du).sum())

    def floor(self, shortfall: NDArray[np.float64]) -> float:
        """The merit's price of a plan below the contact floor: `floor_weight` per metre."""
        return self.floor_weight * float(shortfall.sum()) if self.floor_weight else 0.0

    def slack(self, blocks: NDArray[np.float64]) -> float:
        """The slack term of eq. 22 over the QP's slack blocks (B, Z), each block priced by
        `MPCConfig.slack_weights` in its order: B = agents gives kappa_1 ||delta_1||^2 +
        kappa_2 ||delta_2||^2 (soft mode only)."""
        if not self.config.soft:
            return 0.0
        weights = self.block_weights[: blocks.shape[0]]
        return float((weights * (blocks**2).sum(axis=1)).sum())


@dataclass
class ExactPlan:
    """A plan evaluated on the exact problem.

    Attributes
    ----------
    inputs : (Z, 3); states : (Z+1, 3), the exact rollout.
    h : per agent (m, Z+1) exact barrier values along the states.
    conditions : per agent (m, Z) exact eq. 20 values without slack.
    shortfall : (2, Z) per agent and step, how far the worst obstacle's condition is below zero
        (0 where all hold): the smallest slack that meets the exact conditions. The user's
        includes the trailer's cane angle bound (the cane rows share the user's slack).
    slack : the shortfall in soft mode (the optimal slack of eq. 22 for these inputs), zeros in
        hard mode.
    slack_blocks : the QP's slack variables at their optimum for these inputs, one row per block
        (soft mode with two kinds: each agent's moving-obstacle slack, then each agent's
        static-obstacle slack; otherwise the agents' shortfalls): the QP's warm start.
    violation : what is left unmet: in hard mode the largest shortfall, in soft mode 0 (the slack
        absorbs it); violation_sum, violation_sq : the shortfalls and their squares summed in
        hard mode (the merit's terms), 0 in soft mode.
    tracking : the eq. 22 cost without the slack term; cost : with it.
    headings : (Z+1,) the user's headings psi_k along the states (the trailer's prediction, or
        theta_k + phi on the rigid cane).
    floor : (2, Z) how far each agent is below the contact floor of the floored obstacles, per
        step (`MPCConfig.contact_floor`); floor_price : its price in the merit.
    """

    inputs: NDArray[np.float64]
    states: NDArray[np.float64]
    h: List[NDArray[np.float64]]
    conditions: List[NDArray[np.float64]]
    shortfall: NDArray[np.float64]
    slack: NDArray[np.float64]
    violation: float
    violation_sum: float
    violation_sq: float
    tracking: float
    cost: float
    headings: NDArray[np.float64]
    slack_blocks: NDArray[np.float64]
    floor: NDArray[np.float64]
    floor_price: float = 0.0

    def merit(self, weight: float, curvature: float = 0.0) -> float:
        """The exact merit `cost + weight * violation_sum + curvature * violation_sq`: in soft
        mode the eq. 22 cost itself (minimised over the slack) plus the price of going below the
        contact floor, in hard mode the cost plus the priced violation."""
        return (
            self.cost
            + weight * self.violation_sum
            + curvature * self.violation_sq
            + self.floor_price
        )


def evaluate(
    cfg: MPCConfig,
    weights: PlanCost,
    x0: NDArray[np.float64],
    inputs: NDArray[np.float64],
    obs: NDArray[np.float64],
    phi: float,
    v_tgt: NDArray[np.float64],
    reference: NDArray[np.float64],
    u_prev: NDArray[np.float64],
    limits: Optional[Tuple[NDArray[np.float64], Optional[NDArray[np.float64]]]] = None,
) -> ExactPlan:
    """Roll `inputs` out exactly and evaluate them on the exact problem (obstacles `obs`
    (m, Z+1, 5), cane angle `phi`). With `limits` = (bounds, per-step acceleration limits or
    None) the inputs are first clipped to what the robot can execute (as `limit_inputs`)."""
    # the cane bound needs the user's family even when there is no obstacle
    agents = cfg.agents if obs.shape[0] or cfg.cane_rows else 0
    bounds, step = limits if limits is not None else (None, None)
    kappa_robot, kappa_user = weights.kappa_slack
    inputs, states, h, conditions, shortfall, tracking, summary, headings = mpc_evaluate(
        x0,
        inputs,
        cfg.dt,
        obs,
        agents,
        cfg.d_safe_robot,
        cfg.d_safe_user,
        cfg.s,
        phi,
        cfg.beta,
        weights.stacked,
        weights.mu_pow,
        v_tgt,
        reference,
        u_prev,
        bounds,
        step,
        kappa_robot,
        kappa_user,
        cfg.trailer,
        cfg.hinge_offset,
        cfg.cane_length,
        cfg.cane_bound,
        cfg.barrier,
    )
    worst, total, squares, slack_cost = summary
    blocks = _slack_blocks(
        cfg, shortfall, states, obs, list(conditions) if obs.shape[0] else [], headings
    )
    if cfg.soft and cfg.slack_kinds == 2:
        slack_cost = weights.slack(blocks)
    if cfg.soft:
        slack, violation, violation_sum, violation_sq = shortfall, 0.0, 0.0, 0.0
    else:
        slack, violation, violation_sum, violation_sq = weights.no_slack, worst, total, squares
    h_list = list(h) if agents else weights.no_barrier(obs.shape[0])
    floor = floor_shortfall(weights, h_list, obs, states)
    return ExactPlan(
        inputs=inputs,
        states=states,
        h=h_list,
        conditions=list(conditions) if obs.shape[0] else [],
        shortfall=shortfall,
        slack=slack,
        violation=violation,
        violation_sum=violation_sum,
        violation_sq=violation_sq,
        tracking=tracking,
        cost=tracking + slack_cost,
        headings=headings,
        slack_blocks=blocks,
        floor=floor,
        floor_price=weights.floor(floor),
    )


def _slack_blocks(
    cfg: MPCConfig,
    shortfall: NDArray[np.float64],
    states: NDArray[np.float64],
    obs: NDArray[np.float64],
    conditions: List[NDArray[np.float64]],
    headings: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The QP's slack variables at their optimum for a plan: the agents' shortfalls, or with
    two kinds the smallest slack of each kind (moving, then static obstacles; per agent) that
    meets the exact conditions (per agent (m, Z)); the cane's bound is in the user's static
    slack, as its rows are."""
    agents = cfg.agents
    if not (cfg.soft and cfg.slack_kinds == 2):
        return shortfall[:agents]
    out = np.zeros((2 * agents, cfg.horizon))
    static = cfg.static_obstacles(obs)
    for agent, rows in enumerate(conditions):
        for kind, chosen in enumerate((~static, static)):
            if chosen.any():
                np.maximum(-rows[chosen].min(axis=0), 0.0, out=out[kind * agents + agent])
    if cfg.cane_rows:
        np.maximum(out[agents + 1], cane_shortfall(cfg, states, headings), out=out[agents + 1])
    return out


def evaluate_reference(
    cfg: MPCConfig,
    weights: PlanCost,
    x0: NDArray[np.float64],
    inputs: NDArray[np.float64],
    obs: NDArray[np.float64],
    phi: float,
    v_tgt: NDArray[np.float64],
    reference: NDArray[np.float64],
    u_prev: NDArray[np.float64],
) -> ExactPlan:
    """`evaluate` in numpy on the numpy rollout and barriers (the C++ kernel's reference)."""
    states = rollout_reference(x0, inputs, cfg.dt)
    z = cfg.horizon
    headings = user_headings_reference(cfg, states, phi)
    h = []
    for agent in range(cfg.agents):
        if agent == 0:
            h.append(_robot_cbf(states[None], obs, cfg.d_safe_robot, cfg.barrier)[0])
        else:
            s, angle, length, held = user_point(cfg, phi, headings)
            h.append(
                _user_cbf(
                    states[None], obs, cfg.d_safe_user, s, angle, length, held, barrier=cfg.barrier
                )[0]
            )
    conditions = [barrier_conditions(cfg, values) for values in h] if obs.shape[0] else []
    shortfall = np.zeros((2, z))
    for agent, rows in enumerate(conditions):
        np.maximum(-rows.min(axis=0), 0.0, out=shortfall[agent])
    if cfg.cane_rows:
        np.maximum(shortfall[1], cane_shortfall(cfg, states, headings), out=shortfall[1])
    if cfg.soft:
        slack, violation, violation_sum, violation_sq = shortfall, 0.0, 0.0, 0.0
    else:
        slack = np.zeros((2, z))
        violation, violation_sum = float(shortfall.max()), float(shortfall.sum())
        violation_sq = float((shortfall * shortfall).sum())
    tracking = weights.tracking(states, inputs, v_tgt, reference, u_prev)
    blocks = _slack_blocks(cfg, shortfall, states, obs, conditions, headings)
    floor = floor_shortfall(weights, h, obs, states)
    return ExactPlan(
        inputs=inputs,
        states=states,
        h=h,
        conditions=conditions,
        shortfall=shortfall,
        slack=slack,
        violation=violation,
        violation_sum=violation_sum,
        violation_sq=violation_sq,
        tracking=tracking,
        cost=tracking + weights.slack(blocks),
        headings=headings,
        slack_blocks=blocks,
        floor=floor,
        floor_price=weights.floor(floor),
    )
