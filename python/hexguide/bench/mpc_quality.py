"""`hexguide bench mpc-quality`: the FC-MPC at its real-time settings against the converged
solution of the same problem.

Seeded random instances, each a slowly varying closed loop: a robot on a route with a bend, the
user pushing it (`v_tgt` drifting), obstacles across the route ahead (static or crossing) and
around the user (beside or behind, some closing in), a measured cane angle on half of them, Z in
{10, 20, 30}, for every CBF variant. The planner at its defaults solves cycle 0 from a fresh
start (*cold*) and then cycles 1, 2, 3, each from the state its own command reached on the exact
kinematics (eq. 12), the reference taken afresh from the route and the obstacles advanced along
their predictions; cycle 3 is *closed loop*. Only instances whose converged solution has an
active barrier at cycle 0 and at cycle 3 are scored.

The converged solution of a cycle's problem is IPOPT on the exact NLP (python/hexguide/bench/
_mpc_nlp.py: exact kinematics and barriers, margin 0, tol 1e-8) started from the real-time plan:
the converged solution in its basin (from rest where that fails). IPOPT from rest gives the
second reference, the best of the two, whose gap shows how often another local minimum is
better (a matter of the basin, not of the real-time settings). Every plan, ours and IPOPT's,
is scored on the exact problem (hexguide.planning.mpc.exact): its exact rollout, the eq. 22 cost
with the smallest slack that meets the exact barrier conditions (soft) or without slack (hard),
and the largest violation of the exact conditions over the whole horizon (hard).
"""

from __future__ import annotations

import argparse
import math
import time
from collections import deque
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any, Deque, Dict, List, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..planning.mpc import FCMPC, MPCConfig, rollout
from ..planning.mpc.barrier import user_positions
from ..planning.mpc.exact import ExactPlan, PlanCost, evaluate
from ..planning.route import Route
from ..sim.scenario import config_overrides
from ._timing import add_output_arguments, emit, markdown_table

NAME = "mpc-quality"
HELP = (
    "FC-MPC real-time plans against the converged (IPOPT) solution: cost gap, barriers, fallbacks"
)

VARIANTS = (("robot", "hard"), ("robot", "soft"), ("robot_user", "hard"), ("robot_user", "soft"))
HORIZONS = (10, 20, 30)
CLOSED_LOOP_CYCLE = 3  # scored after this many closed-loop cycles
M_PAD = 8  # IPOPT's NLP has rows for this many obstacles; instances have fewer, padded far away
ACTIVE = 1e-4  # a barrier condition at most this (m) at the converged solution is active
FEASIBLE = 1e-6  # IPOPT's plan is feasible when its exact violation is at most this (hard)
GAP_FLOOR = 1e-3  # relative gaps are taken against max(reference cost, this)
FAR = np.array([1e3, 1e3, 0.3, 0.3, 0.0])


@dataclass
class Scene:
    """One instance: where the robot starts, the route, the push and the obstacles' motion."""

    start: NDArray[np.float64]
    route: Route
    speed: float
    v_tgt: NDArray[np.float64]
    drift: NDArray[np.float64]
    u_prev: NDArray[np.float64]
    cane_angle: Optional[float]
    centres: NDArray[np.float64]
    velocities: NDArray[np.float64]
    shapes: NDArray[np.float64]

    def obstacles(self, cycle: int, horizon: int, dt: float) -> NDArray[np.float64]:
        t = (cycle + np.arange(horizon + 1)) * dt
        out = np.empty((self.centres.shape[0], horizon + 1, 5))
        out[..., :2] = self.centres[:, None] + self.velocities[:, None] * t[None, :, None]
        out[..., 2:] = self.shapes[:, None]
        return out

    def push(self, cycle: int) -> NDArray[np.float64]:
        return self.v_tgt + cycle * self.drift


def scene(rng: np.random.Generator, hard: bool, cfg: MPCConfig) -> Scene:
    """A random instance in world coordinates (the planner's frame change is exercised too), for
    the configuration's user model and safety distances."""
    d_user, d_robot = cfg.d_safe_user, cfg.d_safe_robot
    start = np.array([rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-math.pi, math.pi)])
    phi = float(rng.uniform(-0.4, 0.4)) if rng.random() < 0.5 else None
    heading = start[2] + rng.uniform(-0.3, 0.3)
    forward = np.array([math.cos(heading), math.sin(heading)])
    normal = np.array([-forward[1], forward[0]])
    origin = start[:2] + rng.uniform(-0.25, 0.25) * normal - 0.3 * forward
    bend_at = rng.uniform(1.0, 2.5)
    bend = heading + rng.uniform(-0.8, 0.8)
    corner = origin + bend_at * forward
    route = Route(
        np.stack([origin, corner, corner + 4.0 * np.array([math.cos(bend), math.sin(bend)])])
    )
    v_tgt = np.array([rng.uniform(-0.1, 0.5), rng.uniform(-0.2, 0.2), rng.uniform(-0.3, 0.3)])
    if rng.random() < 0.3:
        v_tgt[:] = 0.0  # the user applies nothing: route tracking alone
    drift = rng.uniform(-0.02, 0.02, 3)
    u_prev = np.clip(v_tgt * rng.uniform(0.3, 1.0) + rng.normal(0, 0.05, 3), -0.5, 0.5)
    th_user = start[2] + (phi or 0.0)
    # where the planner's user model puts the user at the start (the trailer's user hangs from
    # the hinge, not from the centre)
    user = user_positions(cfg, start[None], phi or 0.0, np.array([th_user]))[0]
    m = int(rng.integers(1, M_PAD + 1))
    centres = np.zeros((m, 2))
    velocities = np.zeros((m, 2))
    shapes = np.zeros((m, 3))
    for j in range(m):
        a = rng.uniform(0.15, 0.6)
        b = a * rng.uniform(0.4, 1.0)
        theta = rng.uniform(-math.pi / 2, math.pi / 2)
        kind = rng.random()
        # the smallest clearance a new obstacle is given: soft instances may start inside
        gap = rng.uniform(0.02 if hard else -0.1, 0.5)
        if kind < 0.5:  # across the route ahead
            along = rng.uniform(0.5, 2.5)
            centre = route.point(np.array([along + 0.3]))[0, :2]
            centre = centre + rng.uniform(-0.5, 0.5) * normal
            reach = d_robot + a + gap
            ahead = centre - start[:2]
            if np.linalg.norm(ahead) < reach:
                centre = start[:2] + ahead / max(np.linalg.norm(ahead), 1e-9) * reach
            vel = rng.uniform(-0.6, 0.6) * normal if rng.random() < 0.5 else np.zeros(2)
        else:  # around the user: beside or behind, some closing in
            angle = th_user + math.pi + rng.uniform(-1.8, 1.8)
            direction = np.array([math.cos(angle), math.sin(angle)])
            centre = user + direction * (d_user + a + gap + 0.05)
            vel = -direction * rng.uniform(0.0, 0.3) if rng.random() < 0.5 else np.zeros(2)
        centres[j] = centre
        velocities[j] = vel
        shapes[j] = (a, b, theta)
    return Scene(start, route, 0.4, v_tgt, drift, u_prev, phi, centres, velocities, shapes)


def real_time_config(
    cbf: str, constraint: str, horizon: int, overrides: Optional[Dict[str, Any]] = None
) -> MPCConfig:
    """The planner's defaults for a variant, with the bench's acceleration bounds and any
    `overrides` of MPCConfig fields (``--set``)."""
    settings: Dict[str, Any] = dict(a_max=1.0, alpha_max=2.0, **(overrides or {}))
    return MPCConfig(horizon=horizon, cbf=cbf, cbf_constraint=constraint, **settings)


@dataclass
class Problem:
    """One cycle's data, in world coordinates."""

    state: NDArray[np.float64]
    v_tgt: NDArray[np.float64]
    reference: NDArray[np.float64]
    obstacles: NDArray[np.float64]
    cane_angle: Optional[float]
    u_prev: NDArray[np.float64]


def problem(sc: Scene, cfg: MPCConfig, cycle: int, state: NDArray[np.float64], u_prev) -> Problem:
    reference, _ = sc.route.reference(state[:2], cfg.horizon, cfg.dt, sc.speed)
    reference[:, 2] += 2.0 * math.pi * round((state[2] - reference[0, 2]) / (2.0 * math.pi))
    return Problem(
        state.copy(),
        sc.push(cycle),
        reference,
        sc.obstacles(cycle, cfg.horizon, cfg.dt),
        sc.cane_angle,
        np.asarray(u_prev, dtype=float).copy(),
    )


class Reference:
    """The converged solutions of a variant's problems: IPOPT on the exact NLP (margin 0,
    tol 1e-8), started from rest and from a given plan."""

    def __init__(self, cfg: MPCConfig) -> None:
        from ._mpc_nlp import IpoptMPC

        self.config = cfg
        self.weights = PlanCost(cfg)
        self.solver = IpoptMPC(replace(cfg, cbf_margin=0.0), M_PAD, tol=1e-8, max_iter=1000)

    def converge(self, pb: Problem, guess: NDArray[np.float64]) -> Optional[ExactPlan]:
        """IPOPT from `guess`, scored on the exact problem; None unless it is feasible."""
        cfg = self.config
        m = pb.obstacles.shape[0]
        far = np.broadcast_to(FAR, (M_PAD - m, cfg.horizon + 1, 5))
        padded = np.concatenate([pb.obstacles, far])
        phi = 0.0 if pb.cane_angle is None else float(pb.cane_angle)
        u, _, _, _, _ = self.solver.solve(
            pb.state, pb.v_tgt, pb.reference, padded, pb.u_prev, phi, initial_inputs=guess
        )
        if not np.all(np.isfinite(u)):
            return None
        u = np.clip(u, -cfg.input_bounds(), cfg.input_bounds())
        plan = evaluate(
            cfg, self.weights, pb.state, u, pb.obstacles, phi, pb.v_tgt, pb.reference, pb.u_prev
        )
        if plan.violation > FEASIBLE or _accel_violation(cfg, u, pb.u_prev) > FEASIBLE:
            return None
        return plan

    def solve(
        self, pb: Problem, ours: NDArray[np.float64]
    ) -> Tuple[Optional[ExactPlan], Optional[ExactPlan]]:
        """(the converged solution in the basin of our plan: IPOPT from it, or from rest when
        that fails; the best feasible of IPOPT from rest and from our plan)."""
        from_rest = self.converge(pb, np.zeros((self.config.horizon, 3)))
        from_ours = self.converge(pb, ours)
        same = from_ours if from_ours is not None else from_rest
        found = [p for p in (from_rest, from_ours) if p is not None]
        best = min(found, key=lambda p: p.cost) if found else None
        return same, best


def _accel_violation(cfg: MPCConfig, u: NDArray[np.float64], u_prev: NDArray[np.float64]) -> float:
    accel = cfg.accel_bounds()
    if accel is None:
        return 0.0
    du = np.abs(np.diff(np.concatenate([u_prev[None], u]), axis=0))
    return float(np.max(du - accel * cfg.dt))


def _active(plan: ExactPlan) -> bool:
    return any(rows.size and float(rows.min()) <= ACTIVE for rows in plan.conditions)


def run_instance(planner: FCMPC, reference: Reference, sc: Scene) -> Dict[str, Any]:
    """Cold and closed-loop scores of one instance (`active`: both scored problems have an
    active barrier at their converged solution, so the instance counts)."""
    cfg = planner.config
    weights = reference.weights
    phi = 0.0 if sc.cane_angle is None else float(sc.cane_angle)
    planner.reset()
    state = sc.start.copy()
    u_prev = sc.u_prev
    scores: Dict[str, Any] = {"fallbacks": 0, "fallbacks_feasible": 0, "violation": 0.0}
    scores.update(active=True, cycle_cpu_ms=[], iterations=[], found_by=[], reasons=[])
    for cycle in range(CLOSED_LOOP_CYCLE + 1):
        pb = problem(sc, cfg, cycle, state, u_prev)
        t0 = time.thread_time()
        sol = planner.solve(
            pb.state, pb.v_tgt, pb.reference, pb.obstacles, pb.cane_angle, pb.u_prev
        )
        scores["cycle_cpu_ms"].append((time.thread_time() - t0) * 1e3)
        scores["iterations"].append(sol.iterations)
        scores["found_by"].append(sol.found_by)
        ours = evaluate(
            cfg, weights, pb.state, sol.inputs, pb.obstacles, phi, pb.v_tgt, pb.reference, pb.u_prev
        )
        if not sol.fallback:  # a fallback is not a plan the planner vouches for
            scores["violation"] = max(scores["violation"], ours.violation)
        scored = cycle in (0, CLOSED_LOOP_CYCLE)
        same, best = reference.solve(pb, sol.inputs) if scored or sol.fallback else (None, None)
        if sol.fallback:
            scores["fallbacks"] += 1
            scores["fallbacks_feasible"] += int(best is not None)
            scores["reasons"].append(sol.fallback_reason)
        if scored:
            key = "cold" if cycle == 0 else "closed"
            if same is None or best is None or not _active(same):
                scores["active"] = False
            else:
                scores[key] = (ours.cost - same.cost) / max(same.cost, GAP_FLOOR)
                scores[key + "_best"] = (ours.cost - best.cost) / max(best.cost, GAP_FLOOR)
                scores[key + "_cost"] = (ours.cost, same.cost, best.cost)
        state = rollout(pb.state, sol.command[None], cfg.dt)[1]
        u_prev = sol.command
    return scores


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--instances", type=int, default=200, help="scored instances per variant")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="worker processes (the table is the same for any number; CPU times are not)",
    )
    parser.add_argument(
        "--set",
        dest="assignments",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a planner setting (an MPCConfig field), e.g. user_heading=coupled",
    )
    add_output_arguments(parser)


def _quantiles(values: List[float]) -> Dict[str, float]:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {"median": math.nan, "p90": math.nan, "worst": math.nan}
    return {
        "median": float(np.median(a)),
        "p90": float(np.quantile(a, 0.9)),
        "worst": float(a.max()),
    }


# Each worker process keeps one planner and one IPOPT reference per (variant, Z, overrides):
# building IPOPT's NLP is the expensive part, and `run_instance` resets the planner first, so a
# reused planner scores an instance exactly as a fresh one would.
_SOLVERS: Dict[Tuple[Any, ...], Tuple[FCMPC, Reference]] = {}


def _solvers(
    cbf: str, constraint: str, z: int, overrides: Dict[str, Any]
) -> Tuple[FCMPC, Reference]:
    key = (cbf, constraint, z, repr(sorted(overrides.items())))  # values may be lists
    if key not in _SOLVERS:
        cfg = real_time_config(cbf, constraint, z, overrides)
        _SOLVERS[key] = (FCMPC(cfg), Reference(cfg))
    return _SOLVERS[key]


def instance_job(job: Tuple[str, str, int, Dict[str, Any], Scene]) -> Dict[str, Any]:
    """One instance, (cbf, constraint, Z, overrides, scene) -> its scores; a pure function of
    its argument, so that the table does not depend on the number of workers."""
    cbf, constraint, z, overrides, sc = job
    planner, reference = _solvers(cbf, constraint, z, overrides)
    scores = run_instance(planner, reference, sc)
    scores["horizon"] = z
    return scores


def run_variant(
    cbf: str,
    constraint: str,
    count: int,
    seed: int,
    overrides: Optional[Dict[str, Any]] = None,
    pool: Optional[Executor] = None,
    workers: int = 1,
) -> Dict[str, Any]:
    """`count` scored instances of one variant, Z taking turns over HORIZONS, on the planner's
    defaults with `overrides` of MPCConfig fields. With a `pool`, up to twice its `workers`
    instances are in flight; they are drawn and scored in the same order as without one, so
    the result is the same."""
    rng = np.random.default_rng([seed, VARIANTS.index((cbf, constraint))])
    extra = dict(overrides or {})
    configs = {z: real_time_config(cbf, constraint, z, extra) for z in HORIZONS}
    drawn = 0

    def next_job() -> Tuple[str, str, int, Dict[str, Any], Scene]:
        nonlocal drawn
        z = HORIZONS[drawn % len(HORIZONS)]
        drawn += 1
        return (cbf, constraint, z, extra, scene(rng, constraint == "hard", configs[z]))

    results: List[Dict[str, Any]] = []
    tried: List[Dict[str, Any]] = []
    in_flight: Deque[Future[Dict[str, Any]]] = deque()
    while len(results) < count:
        if pool is None:
            scores = instance_job(next_job())
        else:
            while len(in_flight) < 2 * workers:
                in_flight.append(pool.submit(instance_job, next_job()))
            scores = in_flight.popleft().result()
        tried.append(scores)
        if scores["active"]:
            results.append(scores)
    for future in in_flight:  # drawn beyond the count: not part of the table
        future.cancel()
    cold = [r["cycle_cpu_ms"][0] for r in results]
    warm = [t for r in results for t in r["cycle_cpu_ms"][1:]]
    found: Dict[str, int] = {}
    for r in results:
        for way in r["found_by"]:
            found[way] = found.get(way, 0) + 1
    return {
        "variant": f"{cbf}/{constraint}",
        "instances": len(results),
        "tried": len(tried),
        "cold": _quantiles([r["cold"] for r in results]),
        "closed_loop": _quantiles([r["closed"] for r in results]),
        "cold_vs_best": _quantiles([r["cold_best"] for r in results]),
        "closed_loop_vs_best": _quantiles([r["closed_best"] for r in results]),
        "other_basin": sum(
            int(r["cold_best"] > r["cold"] + 0.01 or r["closed_best"] > r["closed"] + 0.01)
            for r in results
        ),
        "violation": max(r["violation"] for r in results),
        "fallbacks": sum(r["fallbacks"] for r in results),
        "fallbacks_feasible": sum(r["fallbacks_feasible"] for r in results),
        "fallbacks_all_tried": sum(r["fallbacks"] for r in tried),
        "fallbacks_feasible_all_tried": sum(r["fallbacks_feasible"] for r in tried),
        "fallback_reasons": [why for r in tried for why in r["reasons"]],
        "found_by": found,
        "cold_cpu_ms": _quantiles(cold),
        "warm_cpu_ms": _quantiles(warm),
        "cold_iterations": _quantiles([r["iterations"][0] for r in results]),
        "warm_iterations": _quantiles([i for r in results for i in r["iterations"][1:]]),
        "results": results,
    }


def _targets(rows: List[Dict[str, Any]]) -> Dict[str, bool]:
    """The issue's targets, over every variant."""
    hard = [r for r in rows if r["variant"].endswith("/hard")]
    return {
        "closed-loop p90 gap <= 1 %": all(r["closed_loop"]["p90"] <= 0.01 for r in rows),
        "cold median gap <= 5 %": all(r["cold"]["median"] <= 0.05 for r in rows),
        "hard exact barriers held to 1 mm": all(r["violation"] <= 1e-3 for r in hard),
        "no fallback where IPOPT finds a plan": all(
            r["fallbacks_feasible_all_tried"] == 0 for r in rows
        ),
    }


def run(args: argparse.Namespace) -> int:
    if args.instances < 1:
        raise ValueError(f"--instances must be >= 1, got {args.instances}")
    overrides = config_overrides(args.assignments)
    MPCConfig(**overrides)  # unknown fields and bad values fail here, before any instance runs
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    pool = ProcessPoolExecutor(max_workers=args.workers) if args.workers > 1 else None
    try:
        rows = [
            run_variant(cbf, con, args.instances, args.seed, overrides, pool, args.workers)
            for cbf, con in VARIANTS
        ]
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    headers = ["CBF", "instances (tried)", "cold gap median %", "p90 %", "worst %"]
    headers += ["closed-loop gap median %", "p90 %", "worst %", "worst violation mm"]
    headers += ["other basin better by > 1 %"]
    headers += ["fallbacks (IPOPT feasible)", "cold iterations median / worst"]
    headers += ["cold CPU ms median / p90", "warm CPU ms median / p90"]
    table = [
        [
            r["variant"],
            f"{r['instances']} ({r['tried']})",
            100 * r["cold"]["median"],
            100 * r["cold"]["p90"],
            100 * r["cold"]["worst"],
            100 * r["closed_loop"]["median"],
            100 * r["closed_loop"]["p90"],
            100 * r["closed_loop"]["worst"],
            1e3 * r["violation"],
            r["other_basin"],
            f"{r['fallbacks_all_tried']} ({r['fallbacks_feasible_all_tried']})",
            f"{r['cold_iterations']['median']:.0f} / {r['cold_iterations']['worst']:.0f}",
            f"{r['cold_cpu_ms']['median']:.2f} / {r['cold_cpu_ms']['p90']:.2f}",
            f"{r['warm_cpu_ms']['median']:.2f} / {r['warm_cpu_ms']['p90']:.2f}",
        ]
        for r in rows
    ]
    targets = _targets(rows)
    summary = "\n" + "; ".join(f"{k}: {'met' if v else 'NOT met'}" for k, v in targets.items())
    for r in rows:
        r.pop("results")
    emit(
        {"variants": rows, "targets": targets}, markdown_table(headers, table) + summary, args.json
    )
    return 0
