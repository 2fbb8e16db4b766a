"""The SQP of one FC-MPC cycle: bounded linearise-and-solve passes with a step check on the exact
problem, margins sized from what the solver and the linearisation actually left, and the elastic
restoration of hard-mode plans (docs/mpc.md, "The real-time SQP").

Each pass linearises about the current plan (its exact rollout), solves the QP warm-started, and
tries the QP's inputs as a step: the full step, then halved ones, rolled out exactly, the first
that lowers the exact merit (eq. 22 with the smallest slack in soft mode; plus `elastic_weight`
times the summed violation of the exact barrier conditions in hard mode) becomes the current
plan. So no pass can make the plan worse on the exact problem, and whatever the budget leaves
is the best plan found. The cycle ends when a step was tiny, gained next to nothing, or was a
short full step that gained what the QP predicted (in hard mode only once no exact condition is
below zero), when no step lowers the merit, or when the passes or the OSQP iterations of the
cycle are used up.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from .config import MPCConfig
from .exact import ExactPlan, PlanCost, evaluate
from .layout import ELASTIC_CURVATURE, QPLayout
from .solver import INEXACT, SOLVED, OSQPCycle

__all__ = ["MARGIN_CAP", "MARGIN_TARGET", "SQP", "STEP_FRACTIONS", "CycleProblem", "SQPResult"]

# the exact barrier condition a binding hard-mode row is steered to (m): just inside the set, so
# that rounding in the rollout cannot put an accepted plan outside it
MARGIN_TARGET = 1e-5
# the largest back-off one row may get (m); a row needing more is left to the restoration
MARGIN_CAP = 0.05
# a step gaining at most this many sqp_merit_tol of the merit is short enough for the model
# agreement test to end the cycle
SHORT_STEP = 10.0
# how far the restoration may raise the price of violation (per metre), doubling per pass
ELASTIC_WEIGHT_CAP = 1e4
# the step lengths the exact merit check tries, longest first
STEP_FRACTIONS = (1.0, 0.5, 0.25, 0.125)


@dataclass
class CycleProblem:
    """One cycle's data in the planning frame; `obstacles` are the ones with QP rows."""

    x0: NDArray[np.float64]
    v_tgt: NDArray[np.float64]
    reference: NDArray[np.float64]
    obstacles: NDArray[np.float64]
    cane_angle: float
    u_prev: NDArray[np.float64]


@dataclass
class SQPResult:
    """What the passes of one cycle found.

    Attributes
    ----------
    plan : the best plan on the exact problem, or None when no pass gave a usable step.
    accepted : steps taken; passes : QPs solved; iterations : OSQP iterations in all.
    solve_time : OSQP's solve time summed (s).
    solver_status : OSQP's status of the last QP, with its verdict when it was inexact.
    inexact : a step came from an inexact OSQP iterate (accepted on its residual).
    found_by : "sqp" (full steps), "shrunk_step" (a step was shortened by the merit check) or
        "elastic" (a hard QP was infeasible or unsolved and the elastic QP took over).
    reason : why the last QP gave no step, or "".
    restoration : why the elastic QP took over (the plain hard QP's status), or "".
    trace : per QP: (which QP, OSQP's status, iterations, step length taken or 0).
    """

    plan: Optional[ExactPlan]
    accepted: int
    passes: int
    iterations: int
    solve_time: float
    solver_status: str
    inexact: bool
    found_by: str
    reason: str
    restoration: str = ""
    trace: List[Tuple[str, str, int, float]] = field(default_factory=list)


class SQP:
    """The QPs of a configuration (the plain one and, in hard mode, the elastic one), their
    solvers and what a cycle hands to the next: the shifted duals and barrier margins."""

    def __init__(self, config: MPCConfig) -> None:
        self.config = config
        self.layout = QPLayout(config)
        self.weights = PlanCost(config)
        hard = config.agents > 0 and not config.soft
        self.elastic_layout: Optional[QPLayout] = QPLayout(config, elastic=True) if hard else None
        # margins are sized in hard mode only: a soft plan's slack is exact, it needs none
        self.n_cbf = self.layout.rows["flr"] - self.layout.rows["cbf"] if hard else 0
        accel = self.layout.acc_step
        self._limits = (self.layout.ubound, accel)
        self.reset()

    def reset(self) -> None:
        """Solvers set up afresh and nothing carried over: the next cycle is a fresh planner's.
        OSQP keeps its adapted step size, factorisation and iterates between solves, so a new
        set-up is the one way to make a reset bit-identical to a new planner."""
        self.solver = OSQPCycle(self.config, self.layout)
        self.elastic_solver = (
            OSQPCycle(self.config, self.elastic_layout) if self.elastic_layout is not None else None
        )
        self.duals: Optional[NDArray[np.float64]] = None
        self.elastic_duals: Optional[NDArray[np.float64]] = None
        self.margins: Optional[NDArray[np.float64]] = np.zeros(self.n_cbf) if self.n_cbf else None

    def evaluate(
        self, pb: CycleProblem, inputs: NDArray[np.float64], limit: bool = False
    ) -> ExactPlan:
        """`inputs` on the exact problem; with `limit`, first clipped to the input and
        acceleration limits."""
        return evaluate(
            self.config,
            self.weights,
            pb.x0,
            inputs,
            pb.obstacles,
            pb.cane_angle,
            pb.v_tgt,
            pb.reference,
            pb.u_prev,
            self._limits if limit else None,
        )

    def shift(self) -> Tuple[Optional[NDArray[np.float64]], Optional[NDArray[np.float64]]]:
        """The previous cycle's duals moved one step along each block's horizon (a warm start
        for this cycle), and the margins likewise."""
        z = self.config.horizon
        if self.margins is not None:
            rows = self.margins.reshape(-1, z)
            rows[:, :-1] = rows[:, 1:].copy()
        duals = None if self.duals is None else self.duals[self.layout.row_shift]
        elastic = None
        if self.elastic_duals is not None and self.elastic_layout is not None:
            elastic = self.elastic_duals[self.elastic_layout.row_shift]
        return duals, elastic

    def run(
        self, pb: CycleProblem, starts: Sequence[NDArray[np.float64]], cold: bool = False
    ) -> SQPResult:
        """The passes of one cycle from the best of the plans `starts` (each (Z, 3), clipped
        to the limits here) by the exact merit; the first wins a tie. A `cold` cycle (nothing
        to warm-start from) gets the cold pass and iteration budgets."""
        cfg = self.config
        z = cfg.horizon
        hard = self.elastic_layout is not None
        weight = cfg.elastic_weight if hard else 0.0
        curvature = ELASTIC_CURVATURE if hard else 0.0
        duals, elastic_duals = self.shift()
        m_kept = pb.obstacles.shape[0]
        # margins of slots without an obstacle this cycle are reset, so they start from zero when
        # an obstacle arrives there
        if self.margins is not None:
            per_slot = self.margins.reshape(cfg.agents, self.layout.m, z)
            per_slot[:, m_kept:] = 0.0
        candidates = [self.evaluate(pb, start, limit=True) for start in starts]
        current = min(candidates, key=lambda plan: plan.merit(weight, curvature))
        budget = cfg.sqp_iteration_budget
        passes = cfg.sqp_passes
        if cold:
            budget = max(budget, cfg.sqp_cold_iteration_budget)
            passes = max(passes, cfg.sqp_cold_passes)
        # a hard QP linearised about a plan that breaks the exact barriers is the likely
        # infeasible one: restore from the start rather than spend iterations proving it
        elastic = hard and current.violation > cfg.cbf_tolerance
        result = SQPResult(None, 0, 0, 0, 0.0, "", False, "sqp", "")
        if elastic:
            result.restoration = (
                f"the starting plan breaks an exact barrier by {current.violation:.1e} m"
            )
        plan: Optional[ExactPlan] = None
        usable_once = False
        for _ in range(passes):
            if budget <= 0:
                break
            layout = self.elastic_layout if elastic else self.layout
            solver = self.elastic_solver if elastic else self.solver
            assert layout is not None and solver is not None
            if elastic:
                layout.q[layout.od :] = weight
            ax = layout.assemble(
                pb.x0,
                current.states,
                current.inputs,
                pb.v_tgt,
                pb.reference,
                pb.obstacles,
                pb.cane_angle,
                current.headings,
                pb.u_prev,
                self.margins,
                current.h,
            )
            solver.update(layout.q, layout.lower, layout.upper, ax)
            solver.set_max_iter(min(cfg.osqp_max_iter, budget))
            warm = layout.x_warm
            warm[: 3 * z] = current.inputs.ravel()
            warm[3 * z : 6 * z] = current.states[1:].ravel()
            if layout.n_psi:
                warm[layout.op : layout.od] = current.headings[1:]
            if layout.nd:
                warm[layout.od :] = current.slack_blocks[: layout.nd // z].ravel()
            y0 = elastic_duals if elastic else duals
            if y0 is None:
                y0 = self._cold_duals(layout)
            model_start = layout.objective(warm)
            info, x_sol, y_sol = solver.solve(warm, y0)
            result.passes += 1
            result.iterations += int(info.iter)
            result.solve_time += float(info.solve_time)
            budget -= int(info.iter)
            status = str(info.status)
            usable = info.status_val == SOLVED
            if not usable and info.status_val in INEXACT:
                # an inexact or capped ADMM iterate is a candidate step only when it meets every
                # row to within the residual; the merit check below still has the last word
                usable = info.prim_res <= cfg.osqp_accept_residual
                verdict = "accepted" if usable else "rejected"
                status = f"{status} ({verdict}, residual {info.prim_res:.1e})"
            result.solver_status = status
            result.trace.append(("elastic" if elastic else "plain", status, int(info.iter), 0.0))
            if usable and (x_sol is None or not np.isfinite(x_sol).all()):
                usable = False
                status = "non-finite solution"
            if not usable:
                if hard and not elastic:
                    elastic = True  # restoration: the same linearisation, barriers elastic
                    result.restoration = f"hard QP: {status}"
                    continue
                result.reason = f"OSQP: {status}"
                break
            assert x_sol is not None and y_sol is not None
            usable_once = True
            if elastic:
                elastic_duals = y_sol
            else:
                duals = y_sol
            direction = x_sol[: 3 * z].reshape(z, 3) - current.inputs
            full = self.evaluate(pb, current.inputs + direction, limit=True)
            if hard:
                self._size_margins(layout, x_sol, full, m_kept)
            base = current.merit(weight, curvature)
            step = None
            for fraction in STEP_FRACTIONS:
                trial = (
                    full
                    if fraction == 1.0
                    else self.evaluate(pb, current.inputs + fraction * direction, limit=True)
                )
                if trial.merit(weight, curvature) < base:
                    step = (fraction, trial)
                    break
            if step is None:
                if hard and full.violation > 0.0:
                    continue  # the step broke an exact barrier: again with the resized margins
                break  # no descent left: converged as far as the QPs can tell
            fraction, current = step
            result.trace[-1] = (*result.trace[-1][:3], fraction)
            plan = current
            result.accepted += 1
            result.inexact |= info.status_val != SOLVED
            if elastic:
                result.found_by = "elastic"
                if current.violation > cfg.cbf_tolerance:
                    # an exact l1 price only restores feasibility above the barriers'
                    # multipliers, which a squeezed user can push past any fixed price: raise
                    # it while the restored plan is still outside the set
                    weight = min(2.0 * weight, ELASTIC_WEIGHT_CAP)
            elif fraction < 1.0 and result.found_by == "sqp":
                result.found_by = "shrunk_step"
            moved = fraction * float(np.abs(direction).max()) if z else 0.0
            gained = base - current.merit(weight, curvature)
            predicted = model_start - float(info.obj_val)
            scale = cfg.sqp_merit_tol * max(abs(base), 1e-12)
            # done when the step was tiny or gained next to nothing, or when it was a short full
            # step that gained what the QP predicted to within the tolerance: the linearisation
            # held along it, so the next QP, posed where this one landed, would gain about that
            # error. A long step (a cold start) can change which barriers bind, which its own
            # agreement cannot show: it always gets another pass.
            small = moved <= cfg.sqp_tol or gained <= scale
            small |= (
                fraction == 1.0
                and gained <= SHORT_STEP * scale
                and abs(gained - predicted) <= scale
            )
            # a hard plan is acceptable up to cbf_tolerance, but the passes go on while any exact
            # condition is below zero: the resized margins usually lift it in one more pass
            if small and current.violation <= 0.0:
                break
        if result.accepted == 0 and usable_once:
            # a usable QP found no step that lowers the exact merit: the starting plan is the
            # best the QPs can tell (in closed loop, the previous optimum shifted)
            plan = current
        if plan is not None:
            result.reason = ""
        result.plan = plan
        self.duals = duals
        self.elastic_duals = elastic_duals
        return result

    def _cold_duals(self, layout: QPLayout) -> NDArray[np.float64]:
        """Dual start without a previous solution: zero, except that an elastic slack at zero
        prices its bound row at the full price (its stationarity condition with no barrier row
        active), which ADMM would otherwise build up from zero over hundreds of iterations."""
        y0 = np.zeros(layout.rows["n"])
        if layout.elastic:
            start = layout.rows["slk"]
            y0[start : start + layout.nd] = -layout.q[layout.od]
        return y0

    def _size_margins(
        self,
        layout: QPLayout,
        x_sol: NDArray[np.float64],
        full: ExactPlan,
        m_kept: int,
    ) -> None:
        """Resize each hard row's back-off from the full step just tried (a second-order
        correction). With the row's bound `l = l0 + cbf_margin + mu` and its linearised
        condition `c_lin` at the QP's solution (the slack taken out), the exact condition `c` of
        the step fell short of the linearisation by `e = c_lin - c`, and the QP itself left the
        row short of its bound by `r` (its residual). A back-off of `target + e + r` would have
        landed the exact condition on `cbf_margin + target`: that is the next pass's margin."""
        if not m_kept or self.margins is None:
            return
        cfg = self.config
        z = cfg.horizon
        values = layout.cbf_row_values(x_sol)
        lower = layout.lower[layout.rows["cbf"] : layout.rows["flr"]]
        per_slot = self.margins.reshape(cfg.agents, layout.m, z)
        rows = values.reshape(cfg.agents, layout.m, z)[:, :m_kept]
        bounds = lower.reshape(cfg.agents, layout.m, z)[:, :m_kept]
        shortfall = np.maximum(bounds - rows, 0.0)
        if layout.nd:
            slack = x_sol[layout.od :].reshape(cfg.agents, 1, z)
            rows = rows - slack
        linear = rows - (bounds - cfg.cbf_margin - per_slot[:, :m_kept])
        for agent, conditions in enumerate(full.conditions):
            error = linear[agent] - conditions
            per_slot[agent, :m_kept] = np.clip(
                MARGIN_TARGET + error + shortfall[agent], 0.0, MARGIN_CAP
            )
