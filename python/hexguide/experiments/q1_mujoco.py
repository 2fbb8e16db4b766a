"""`hexguide run q1-mujoco`: the paper's Q1 (Section IV.B(1), Fig. 9) on the MuJoCo hexapod.

The user pushes 20 N forward, pulls 20 N back, pushes 15 N sideways and twists 5 N m at the
cane; the robot estimates the wrench from its own measurements (ForceEstimator), turns it into
v_tgt (ForceCompliance) and walks with it (tripod gait), once from standing and once while
walking forward at 0.3 m/s. Scores the estimated (Fx, Fy, Mz) against the applied wrench from
0.3 s after each step (onset and release) and checks that the robot comes to rest.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

NAME = "q1-mujoco"
HELP = "Q1 in MuJoCo: estimated vs applied user wrench and the force-compliant motion (Fig. 9)"

# (wrench index, size): Fx +20 N, Fx -20 N, Fy +15 N, Mz +5 N m.
STEPS: Tuple[Tuple[int, float], ...] = ((0, 20.0), (0, -20.0), (1, 15.0), (5, 5.0))
AXES = {0: "Fx", 1: "Fy", 5: "Mz"}
SETTLE = 0.3  # s after a step before it is scored
BOUNDS = {"standing": 0.10, "walking": 0.25}
WALK_SPEED = 0.3


@dataclass
class Trace:
    t: np.ndarray
    truth: np.ndarray  # (n, 6)
    estimate: np.ndarray  # (n, 6)
    v_tgt: np.ndarray  # (n, 3)
    command: np.ndarray  # (n, 3)
    velocity: np.ndarray  # (n, 3) measured base (vx, vy, wz)
    schedule: List[Tuple[float, float, int, float]]  # (t_on, t_off, index, size)
    t_end: float


def simulate(
    mode: str,
    hold: float = 2.0,
    rest: float = 2.0,
    seed: int = 0,
    formulation: str = "feet-per-sample",
) -> Trace:
    """Run one Q1 trial; `mode` is "standing" or "walking"."""
    from ..force import ForceCompliance, ForceConfig
    from ..force.estimation import EstimatorConfig, ForceEstimator
    from ..sim.force_sensing import RobotSensors
    from ..sim.hexapod import HexapodSim

    if mode not in BOUNDS:
        raise ValueError(f"mode must be one of {sorted(BOUNDS)}, got {mode!r}")
    sim = HexapodSim()
    sensors = RobotSensors(sim, seed=seed)
    est_cfg = EstimatorConfig(formulation=formulation)
    estimator = ForceEstimator(est_cfg)
    mass = float(np.sum(sim.model.body_mass))
    fc = ForceCompliance(
        ForceConfig(
            dt=est_cfg.dt,
            window=100,
            gamma=0.99,
            mass=mass,
            yaw_inertia=0.45,
            force_deadband=4.0,
            moment_deadband=1.2,
            max_velocity=(0.1 if mode == "walking" else 0.3, 0.25, 0.5),
            max_acceleration=(1.5, 1.5, 3.0),
        )
    )
    base = np.array([WALK_SPEED if mode == "walking" else 0.0, 0.0, 0.0])
    dt = sim.dt
    every = round(est_cfg.dt / dt)
    warmup = 1.0
    schedule = []
    t = warmup
    for index, size in STEPS:
        schedule.append((t, t + hold, index, size))
        t += hold + rest
    t_end = t
    n = round(t_end / dt)
    rows: Dict[str, List[Any]] = {k: [] for k in ("t", "truth", "est", "vt", "cmd", "vel")}
    v_tgt = np.zeros(3)
    for k in range(n):
        time = k * dt
        wrench = np.zeros(6)
        for t_on, t_off, index, size in schedule:
            if t_on <= time < t_off:
                wrench[index] = size
        sim.set_user_wrench(wrench)
        ramp = min(1.0, time / 0.5)  # the walking trial accelerates to its speed first
        command = base * ramp + v_tgt
        sim.step(command)
        if k % every == every - 1:
            estimate = estimator.update(sensors.read())
            if abs(time - (warmup - 0.1)) < 0.5 * dt * every:
                estimator.zero()  # tare with nobody on the cane
            if time >= warmup:
                v_tgt = fc.update(estimate)
            rows["t"].append(time)
            rows["truth"].append(wrench)
            rows["est"].append(estimate)
            rows["vt"].append(v_tgt)
            rows["cmd"].append(command)
            rows["vel"].append(sim.base_velocity())
    return Trace(
        t=np.array(rows["t"]),
        truth=np.array(rows["truth"]),
        estimate=np.array(rows["est"]),
        v_tgt=np.array(rows["vt"]),
        command=np.array(rows["cmd"]),
        velocity=np.array(rows["vel"]),
        schedule=schedule,
        t_end=t_end,
    )


def score(trace: Trace, mode: str) -> Dict[str, Any]:
    """RMS estimation errors per step (onset and release windows), as fractions of the step."""
    out: Dict[str, Any] = {"mode": mode, "bound": BOUNDS[mode], "steps": []}
    ends = [s[0] for s in trace.schedule[1:]] + [trace.t_end]
    worst = 0.0
    for (t_on, t_off, index, size), t_next in zip(trace.schedule, ends):
        entry: Dict[str, Any] = {"axis": AXES[index], "size": size}
        for label, a, b in (("onset", t_on + SETTLE, t_off), ("release", t_off + SETTLE, t_next)):
            sel = (trace.t >= a) & (trace.t < b)
            err = trace.estimate[sel] - trace.truth[sel]
            rms = np.sqrt(np.mean(err**2, axis=0))
            frac = float(rms[index] / abs(size))
            worst = max(worst, frac)
            entry[label] = {
                "rms": float(rms[index]),
                "fraction": frac,
                "rms_all": {AXES[i]: float(rms[i]) for i in (0, 1, 5)},
            }
        # At rest after release: the measured speed in the last 0.3 s before the next step.
        sel = (trace.t >= t_next - 0.3) & (trace.t < t_next)
        entry["speed_at_rest"] = float(np.max(np.abs(trace.velocity[sel, :2])))
        entry["v_tgt_at_rest"] = float(np.max(np.abs(trace.v_tgt[sel])))
        sel = (trace.t >= t_on) & (trace.t < t_off)
        comp = {0: 0, 1: 1, 5: 2}[index]
        entry["peak_velocity"] = float(np.max(np.abs(trace.velocity[sel, comp])))
        out["steps"].append(entry)
    out["worst_fraction"] = worst
    out["passed"] = worst <= BOUNDS[mode]
    return out


def plot(traces: Dict[str, Trace], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        3, len(traces), figsize=(6.5 * len(traces), 8), sharex="col", squeeze=False
    )
    for col, (mode, tr) in enumerate(traces.items()):
        for row, (index, unit, vlabel, vunit) in enumerate(
            ((0, "N", "vx", "m/s"), (1, "N", "vy", "m/s"), (5, "N m", "wz", "rad/s"))
        ):
            ax = axes[row, col]
            ax.plot(tr.t, tr.truth[:, index], "k--", lw=1.2, label="applied")
            ax.plot(tr.t, tr.estimate[:, index], "tab:red", lw=0.8, label="estimated")
            ax.set_ylabel(f"{AXES[index]} ({unit})")
            twin = ax.twinx()
            twin.plot(tr.t, tr.command[:, row], "tab:blue", lw=1.0, label=f"{vlabel} command")
            twin.set_ylabel(f"{vlabel} ({vunit})", color="tab:blue")
            if row == 0:
                ax.set_title(f"{mode}")
                lines = ax.get_legend_handles_labels()
                tl = twin.get_legend_handles_labels()
                ax.legend(lines[0] + tl[0], lines[1] + tl[1], loc="upper right", fontsize=8)
        axes[-1, col].set_xlabel("time (s)")
    fig.suptitle(
        "Q1 in MuJoCo: user wrench estimated from motor torques and the compliant velocity"
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run_q1(
    hold: float = 2.0,
    rest: float = 2.0,
    seed: int = 0,
    out: Optional[Path] = None,
    formulation: str = "feet-per-sample",
) -> Dict[str, Any]:
    """Both trials, scored; writes the figure into `out` if given."""
    traces = {
        mode: simulate(mode, hold, rest, seed, formulation) for mode in ("standing", "walking")
    }
    results = {mode: score(tr, mode) for mode, tr in traces.items()}
    for res in results.values():
        res["formulation"] = formulation
    if out is not None:
        plot(traces, Path(out) / "q1_mujoco.png")
    return results


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="out/q1-mujoco", help="directory for the figure")
    parser.add_argument("--hold", type=float, default=2.0, help="seconds each force is held")
    parser.add_argument("--rest", type=float, default=2.0, help="seconds between forces")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    parser.add_argument(
        "--formulation",
        default="feet-per-sample",
        choices=("feet-per-sample", "joint"),
        help="estimator formulation (see hexguide.force.estimation.EstimatorConfig)",
    )
    parser.add_argument("--json", action="store_true", help="print results as JSON")


def run(args: argparse.Namespace) -> int:
    if args.hold <= SETTLE or args.rest <= SETTLE:
        raise ValueError(f"hold and rest must exceed the {SETTLE} s settling time")
    results = run_q1(args.hold, args.rest, args.seed, Path(args.out), args.formulation)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for mode, res in results.items():
            print(f"{mode} ({res['formulation']}): bound {res['bound']:.0%} of each step")
            print(
                "| step | onset RMS | onset % | release RMS | release % | peak speed "
                "| speed at rest | v_tgt at rest |"
            )
            print("|---|---|---|---|---|---|---|---|")
            for s in res["steps"]:
                print(
                    f"| {s['axis']} {s['size']:+g} | {s['onset']['rms']:.3f} | "
                    f"{100 * s['onset']['fraction']:.1f} | {s['release']['rms']:.3f} | "
                    f"{100 * s['release']['fraction']:.1f} | {s['peak_velocity']:.3f} | "
                    f"{s['speed_at_rest']:.3f} | {s['v_tgt_at_rest']:.3f} |"
                )
            verdict = "PASS" if res["passed"] else "FAIL"
            print(f"worst {100 * res['worst_fraction']:.1f} % -> {verdict}\n")
        print(f"figure: {Path(args.out) / 'q1_mujoco.png'}")
    return 0 if all(r["passed"] for r in results.values()) else 1
