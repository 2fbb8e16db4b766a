"""`hexguide bench mpc`: time per control cycle of the FC-MPC against IPOPT on the same problems.

Each case runs a seeded closed loop on the exact kinematics (eq. 12) at the planner's default
settings (the real-time SQP of docs/mpc.md), its first cycles (a fresh planner's warm-up)
untimed: the robot follows a straight route with a sideways push from the user while `m`
pedestrians cross on constant-velocity predictions. Ours is timed around `FCMPC.solve()` (the
whole cycle: its passes with their assembly, in-place OSQP update, solve and exact step check,
from Python); the reference is CasADi/IPOPT on the exact NLP of the same cycle
(same state, previous command, reference and obstacles), warm-started from its own previous
solution shifted by one step, timed around the solver call. Ours is also timed in thread CPU
time, which a shared machine's scheduler does not inflate.
"""

from __future__ import annotations

import argparse
import gc
import time
from typing import Any, Dict, List

import numpy as np

from ..planning.mpc import FCMPC, MPCConfig, rollout
from ._timing import add_output_arguments, emit, markdown_table, summarize

NAME = "mpc"
HELP = "FC-MPC cycle time (ours on OSQP vs CasADi/IPOPT), Z x m x CBF variant"

VARIANTS = (("robot", "hard"), ("robot", "soft"), ("robot_user", "hard"), ("robot_user", "soft"))
WARMUP = 3  # first cycles of a fresh planner (first factorisation, caches) are not timed
TARGET = {"horizon": 20, "m": 10, "variant": "robot_user/soft"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--quick", action="store_true", help="Z in {10, 20}, m in {0, 10}, short runs"
    )
    parser.add_argument("--cycles", type=int, default=None, help="closed-loop cycles per case")
    parser.add_argument("--ipopt-cycles", type=int, default=None, help="IPOPT solves per case")
    parser.add_argument("--no-ipopt", action="store_true", help="time ours only")
    parser.add_argument("--seed", type=int, default=0)
    add_output_arguments(parser)


def _scenario(rng: np.random.Generator, m: int, z: int, dt: float):
    starts = np.stack(
        [rng.uniform(1.5, 9.0, m), rng.choice([-1.0, 1.0], m) * rng.uniform(1.0, 3.5, m)], 1
    )
    speeds = rng.uniform(0.3, 0.9, m)
    heading = np.arctan2(-np.sign(starts[:, 1]), rng.uniform(-0.6, 0.6, m))
    velocity = np.stack([speeds * np.sin(heading) * 0.3, speeds * np.cos(heading)], 1)
    velocity[:, 1] = -np.sign(starts[:, 1]) * speeds
    axes = np.stack(
        [rng.uniform(0.3, 0.5, m), rng.uniform(0.2, 0.3, m), rng.uniform(-1.5, 1.5, m)], 1
    )
    axes[:, 1] = np.minimum(axes[:, 0], axes[:, 1])

    def obstacles(i: int) -> np.ndarray:
        t = (i + np.arange(z + 1)) * dt
        out = np.zeros((m, z + 1, 5))
        out[..., :2] = starts[:, None, :] + velocity[:, None, :] * t[None, :, None]
        out[..., 2:] = axes[:, None, :]
        return out

    return obstacles


def _reference(x: np.ndarray, z: int, dt: float, speed: float = 0.4) -> np.ndarray:
    ref = np.zeros((z + 1, 3))
    ref[:, 0] = max(x[0], 0.0) + speed * dt * np.arange(z + 1)
    return ref


def _case(z: int, m: int, cbf: str, constraint: str, args: argparse.Namespace) -> Dict[str, Any]:
    cfg = MPCConfig(
        horizon=z, m_max=max(m, 1), cbf=cbf, cbf_constraint=constraint, a_max=1.0, alpha_max=2.0
    )
    mpc = FCMPC(cfg)
    rng = np.random.default_rng(args.seed + 1000 * z + m)
    obstacles = _scenario(rng, m, z, cfg.dt)
    x = np.zeros(3)
    times: List[float] = []
    osqp_times: List[float] = []
    cpu_times: List[float] = []
    fallbacks = 0
    passes: List[int] = []
    problems = []
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for i in range(args.cycles):
            v_tgt = np.array([0.0, 0.15 * np.sin(0.05 * i), 0.0])
            ref = _reference(x, z, cfg.dt)
            obs = obstacles(i)
            u_prev = mpc.last_command
            c0 = time.thread_time()
            t0 = time.perf_counter()
            sol = mpc.solve(x, v_tgt, ref, obs)
            elapsed = time.perf_counter() - t0
            cpu = time.thread_time() - c0
            if i >= WARMUP:
                times.append(elapsed)
                cpu_times.append(cpu)
                osqp_times.append(sol.solve_time)
            fallbacks += int(sol.fallback)
            if i >= WARMUP:
                passes.append(sol.sqp_passes)
            if len(problems) < args.ipopt_cycles:
                problems.append((x.copy(), v_tgt, ref, obs, u_prev))
            x = rollout(x, sol.command[None], cfg.dt)[1]
    finally:
        if gc_was:
            gc.enable()
    ours = summarize(times)
    row: Dict[str, Any] = {
        "horizon": z,
        "m": m,
        "variant": f"{cbf}/{constraint}",
        "ours": ours.to_dict(),
        "ours_cpu": summarize(cpu_times).to_dict(),
        "osqp_median": float(np.median(osqp_times)),
        "passes_mean": float(np.mean(passes)),
        "fallback_rate": fallbacks / args.cycles,
    }
    if not args.no_ipopt:
        row["ipopt"] = _ipopt(cfg, m, problems)
        row["speedup"] = row["ipopt"]["median"] / ours.median
    return row


def _ipopt(cfg: MPCConfig, m: int, problems) -> Dict[str, Any]:
    from ._mpc_nlp import IpoptMPC

    solver = IpoptMPC(cfg, m, tol=1e-6, max_iter=300)
    times: List[float] = []
    failures = 0
    previous = None
    for x, v_tgt, ref, obs, u_prev in problems:
        guess = None if previous is None else np.concatenate([previous[1:], previous[-1:]])
        t0 = time.perf_counter()
        u, _, _, _, ok = solver.solve(
            x, v_tgt, ref, obs, u_prev, initial_inputs=guess, warm=previous is not None
        )
        times.append(time.perf_counter() - t0)
        failures += int(not ok)
        previous = u
    result = summarize(times).to_dict()
    result["failures"] = failures
    return result


def _control(samples: int) -> Dict[str, Any]:
    """A fixed numpy workload of about the same length as a cycle, timed the same way: its p99
    shows how much of a p99 the machine's scheduler adds on its own."""
    a = np.random.default_rng(0).random((60, 60))

    def work() -> float:
        total = 0.0
        for _ in range(25):
            total += float((a @ a).sum())
        return total

    for _ in range(WARMUP):
        work()
    wall: List[float] = []
    cpu: List[float] = []
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for _ in range(samples):
            c0 = time.thread_time()
            t0 = time.perf_counter()
            work()
            wall.append(time.perf_counter() - t0)
            cpu.append(time.thread_time() - c0)
    finally:
        if gc_was:
            gc.enable()
    return {"wall": summarize(wall).to_dict(), "cpu": summarize(cpu).to_dict()}


def run(args: argparse.Namespace) -> int:
    if args.quick:
        horizons, ms = (10, 20), (0, 10)
        args.cycles = args.cycles or 60
        args.ipopt_cycles = args.ipopt_cycles or 6
    else:
        horizons, ms = (10, 20, 30), (0, 5, 10, 20)
        args.cycles = args.cycles or 400
        args.ipopt_cycles = args.ipopt_cycles or 20
    control = _control(args.cycles)
    rows = []
    for z in horizons:
        for m in ms:
            for cbf, constraint in VARIANTS:
                rows.append(_case(z, m, cbf, constraint, args))
    headers = ["Z", "m", "CBF", "ours median ms", "ours p99 ms", "ours CPU p99 ms"]
    headers += ["OSQP median ms", "QPs per cycle", "fallback %"]
    if not args.no_ipopt:
        headers += ["IPOPT median ms", "IPOPT p99 ms", "speed-up"]
    table_rows = []
    for r in rows:
        line = [
            r["horizon"],
            r["m"],
            r["variant"],
            r["ours"]["median"] * 1e3,
            r["ours"]["p99"] * 1e3,
            r["ours_cpu"]["p99"] * 1e3,
            r["osqp_median"] * 1e3,
            r["passes_mean"],
            100.0 * r["fallback_rate"],
        ]
        if not args.no_ipopt:
            line += [r["ipopt"]["median"] * 1e3, r["ipopt"]["p99"] * 1e3, r["speedup"]]
        table_rows.append(line)
    target = next((r for r in rows if all(r[k] == v for k, v in TARGET.items())), None)
    summary = ""
    if target is not None:
        checks = [
            f"median {target['ours']['median'] * 1e3:.3f} ms (target <= 1.5)",
            f"p99 {target['ours']['p99'] * 1e3:.3f} ms (target <= 4)",
            f"CPU-time p99 {target['ours_cpu']['p99'] * 1e3:.3f} ms",
        ]
        if "speedup" in target:
            checks.append(f"{target['speedup']:.1f}x faster than IPOPT (target >= 20)")
        summary = "\nZ=20, m=10, robot-user soft, default settings: " + "; ".join(checks)
    wall, cpu = control["wall"], control["cpu"]
    summary += (
        f"\ncontrol (fixed numpy work, timed the same way): median {wall['median'] * 1e3:.3f} ms,"
        f" p99 {wall['p99'] * 1e3:.3f} ms wall, {cpu['p99'] * 1e3:.3f} ms CPU"
    )
    emit(
        {"cases": rows, "target": target, "control": control},
        markdown_table(headers, table_rows) + summary,
        args.json,
    )
    return 0
