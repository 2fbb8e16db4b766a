"""`hexguide bench mpc_conflict`: OSQP effort on the FC-MPC's hardest QPs, conflicting safe sets.

Reproducible closed loops (exact kinematics, eq. 12) whose QPs are the ones ADMM finds hard:

- *posts, user first / robot first*: robot and user between two rows of large posts, so close
  that no pose keeps both safe (the robot needs x <= -0.25, the user x >= 0.2); weak FC/smoothness
  weights (0.05), kappa 1e2 / 1e5 or swapped. Every cycle is a genuine conflict.
- *intruders*: soft robot-user FC-MPC with the default weights (Z = 20, acceleration bounds) while
  pedestrians walk straight through robot and user; seeded.

Each scenario runs twice: with the iteration cap and the cycle's iteration budget lifted (the
iterations a cycle *needs* to meet the tolerances) and with the planner's default real-time
settings (how many cycles use their whole budget or fall back).
"""

from __future__ import annotations

import argparse
from functools import partial
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

from ..planning.mpc import FCMPC, MPCConfig, rollout
from ._timing import add_output_arguments, emit, markdown_table

NAME = "mpc_conflict"
HELP = "OSQP iterations and time of the FC-MPC on conflicting safe sets (posts, intruders)"

Scenario = Tuple[
    MPCConfig,
    int,
    Callable[[int], np.ndarray],
    Optional[Callable[[np.ndarray], np.ndarray]],
    Callable[[int], np.ndarray],
]


def posts(kappa_robot: float, kappa_user: float, **overrides: Any) -> Scenario:
    """Robot and user between two rows of posts (radius 0.6 m every 0.1 m, faces 1.1 m apart):
    disjoint safe sets for the whole run. Returns (config, cycles, v_tgt, reference, obstacles)."""
    settings: Dict[str, Any] = dict(
        horizon=12,
        cbf="robot_user",
        cbf_constraint="soft",
        Q=0.0,
        Q_terminal=0.0,
        R=0.05,
        S=0.05,
        kappa_robot=kappa_robot,
        kappa_user=kappa_user,
        w_max=0.05,
        m_max=6,
        s=0.9,
        d_safe_robot=0.35,
        d_safe_user=0.3,
        # both agents start inside the contact floor of these static posts, which would hold
        # them where they are: off, so that the slacks' priority alone decides
        contact_floor="none",
    )
    settings.update(overrides)
    cfg = MPCConfig(**settings)
    z = cfg.horizon
    ys = np.arange(-2.0, 2.0001, 0.1)
    n = len(ys)
    grid = np.zeros((2 * n, z + 1, 5))
    grid[:n, :, 0] = 0.7  # faces at x = 0.1
    grid[n:, :, 0] = -1.6  # faces at x = -1.0
    grid[:, :, 1] = np.concatenate([ys, ys])[:, None]
    grid[:, :, 2:4] = 0.6
    return cfg, 40, lambda i: np.zeros(3), None, lambda i: grid


def intruders(seed: int, **overrides: Any) -> Scenario:
    """Three pedestrians heading for the robot's start, passing through robot and user."""
    rng = np.random.default_rng(seed)
    settings: Dict[str, Any] = dict(horizon=20, m_max=4, a_max=1.0, alpha_max=2.0)
    settings.update(overrides)
    cfg = MPCConfig(**settings)
    z = cfg.horizon
    m = 3
    start = np.stack([rng.uniform(0.5, 2.5, m), rng.uniform(-1.5, 1.5, m)], 1)
    velocity = -start / rng.uniform(1.0, 2.5, (m, 1))
    axes = np.stack(
        [rng.uniform(0.3, 0.5, m), rng.uniform(0.2, 0.3, m), rng.uniform(-1.0, 1.0, m)], 1
    )

    def obstacles(i: int) -> np.ndarray:
        t = (i + np.arange(z + 1)) * cfg.dt
        out = np.zeros((m, z + 1, 5))
        out[..., :2] = start[:, None] + velocity[:, None] * t[None, :, None]
        out[..., 2:] = axes[:, None]
        return out

    def reference(x: np.ndarray) -> np.ndarray:
        ref = np.zeros((z + 1, 3))
        ref[:, 0] = x[0] + 0.04 * np.arange(z + 1)
        return ref

    return cfg, 40, lambda i: np.array([0.2, 0.0, 0.0]), reference, obstacles


SCENARIOS: Dict[str, Callable[..., Scenario]] = {
    "posts, user first": lambda **kw: posts(1e2, 1e5, **kw),
    "posts, robot first": lambda **kw: posts(1e5, 1e2, **kw),
    **{f"intruders {seed}": partial(intruders, seed) for seed in range(4)},
}


def closed_loop(scenario: Scenario) -> Dict[str, List[Any]]:
    """Run a scenario; per cycle: iterations, OSQP solve time (s), status, min h of robot/user."""
    cfg, cycles, v_tgt, reference, obstacles = scenario
    mpc = FCMPC(cfg)
    x = np.zeros(3)
    log: Dict[str, List[Any]] = {"iterations": [], "solve_time": [], "status": []}
    log.update({"h_robot": [], "h_user": []})
    for i in range(cycles):
        obs = obstacles(i)
        sol = mpc.solve(x, v_tgt(i), reference(x) if reference else None, obs)
        log["iterations"].append(sol.iterations)
        log["solve_time"].append(sol.solve_time)
        log["status"].append(sol.status)
        log["h_robot"].append(float(sol.h_robot[:, 0].min()))
        log["h_user"].append(float(sol.h_user[:, 0].min()))
        x = rollout(x, sol.command[None], cfg.dt)[1]
    return log


def _summary(log: Dict[str, List[Any]], cold: int, warm: int) -> Dict[str, Any]:
    """Iterations and time of a run; `at_cap`: cycles that used their whole iteration budget
    (`cold` for the fresh planner's first cycle, `warm` for the others)."""
    its = np.asarray(log["iterations"])
    times = np.asarray(log["solve_time"])
    budgets = np.full(its.size, warm)
    budgets[:1] = max(cold, warm)
    return {
        "cycles": int(its.size),
        "iter_median": float(np.median(its)),
        "iter_max": int(its.max()),
        "iter_max_at": int(np.argmax(its)),
        "at_cap": int(np.sum(its >= budgets)),
        "not_solved": sum(s != "solved" for s in log["status"]),
        "fallbacks": sum(s.startswith("fallback") for s in log["status"]),
        "osqp_median_ms": float(np.median(times) * 1e3),
        "osqp_max_ms": float(times.max() * 1e3),
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_output_arguments(parser)


def run(args: argparse.Namespace) -> int:
    rows = []
    for name, make in SCENARIOS.items():
        default_cfg = make()[0]
        needed = closed_loop(make(osqp_max_iter=1_000_000, sqp_iteration_budget=10_000_000))
        real_time = closed_loop(make())
        rows.append(
            {
                "scenario": name,
                "needed": _summary(needed, 10_000_000, 10_000_000),
                "default": _summary(
                    real_time,
                    default_cfg.sqp_cold_iteration_budget,
                    default_cfg.sqp_iteration_budget,
                ),
                "budget": default_cfg.sqp_iteration_budget,
            }
        )
    headers = ["scenario", "cycles", "iters needed median", "max", "OSQP max ms (unbounded)"]
    headers += ["default: budget used up", "not solved", "fallback", "OSQP max ms"]
    table = [
        [
            r["scenario"],
            r["needed"]["cycles"],
            r["needed"]["iter_median"],
            r["needed"]["iter_max"],
            r["needed"]["osqp_max_ms"],
            r["default"]["at_cap"],
            r["default"]["not_solved"],
            r["default"]["fallbacks"],
            r["default"]["osqp_max_ms"],
        ]
        for r in rows
    ]
    emit({"scenarios": rows}, markdown_table(headers, table), args.json)
    return 0
