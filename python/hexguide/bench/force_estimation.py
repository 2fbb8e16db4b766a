"""`hexguide bench force-estimation`: one wrench-estimator sample (`ForceEstimator.update`:
accelerations, tau_dyn, J^T, RLS) on the robot's dynamics from Pinocchio against the same sample
on MuJoCo's, timed in the same run on the same measurements.

The measurements are the simulated hexapod walking sideways under a push (MuJoCo's physics and
the simulated sensors), recorded once; both estimators then replay the same sequence. Beside the
whole sample, the dynamics alone (set the state, tau_dyn, J^T) are timed for each library.
"""

from __future__ import annotations

import argparse
from typing import Any, Callable, Dict, List

import numpy as np

from ._timing import add_output_arguments, emit, markdown_table, measure

NAME = "force-estimation"
HELP = "one wrench-estimator sample with Pinocchio's dynamics vs MuJoCo's, same measurements"
LIBRARIES = ("pinocchio", "mujoco")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--samples", type=int, default=500, help="recorded measurements")
    parser.add_argument("--repeat", type=int, default=3000, help="timed calls per variant")
    parser.add_argument("--seed", type=int, default=0)
    add_output_arguments(parser)


def _record(samples: int, seed: int) -> List[Any]:
    from ..sim.force_sensing import RobotSensors
    from ..sim.hexapod import HexapodSim

    sim = HexapodSim()
    sensors = RobotSensors(sim, seed=seed)
    for _ in range(300):  # settle on the feet
        sim.step()
    sim.set_user_wrench([0.0, 12.0, 0.0, 0.0, 0.0, 1.0])
    out = []
    for _ in range(samples):
        sim.step((0.0, 0.1, 0.0))
        sim.step((0.0, 0.1, 0.0))  # the estimator runs at 500 Hz, the physics at 1 kHz
        out.append(sensors.read())
    return out


def run(args: argparse.Namespace) -> int:
    from ..force.estimation import EstimatorConfig, ForceEstimator

    if args.samples < 2 or args.repeat < 1:
        raise ValueError("samples must be at least 2 and repeat at least 1")
    measurements = _record(int(args.samples), int(args.seed))
    estimators = {name: ForceEstimator(EstimatorConfig(dynamics=name)) for name in LIBRARIES}
    # The same sequence through both: the estimates must agree before timing means anything.
    wrenches = {
        name: np.array([e.update(z) for z in measurements]) for name, e in estimators.items()
    }
    agree = float(np.max(np.abs(wrenches["pinocchio"] - wrenches["mujoco"])))

    def cycle(step: Callable[[Any], Any]) -> Callable[[], None]:
        state = {"i": 0}

        def call() -> None:
            i = state["i"] = (state["i"] + 1) % len(measurements)
            step(measurements[i])

        return call

    def dynamics_only(estimator: Any) -> Callable[[Any], Any]:
        dyn = estimator.jacobian
        qacc = np.zeros(25)

        def step(z: Any) -> Any:
            dyn.set_state(
                z.base_quat,
                z.base_velocity,
                z.gyro,
                z.joint_pos,
                z.joint_vel,
                z.cane_angle,
                z.cane_rate,
            )
            return dyn.tau_dyn(qacc), dyn.regressor()

        return step

    rounds = 5
    per_round = max(1, int(args.repeat) // rounds)
    times: Dict[str, List[float]] = {}
    for _ in range(rounds):  # interleaved, so a slow phase of the machine hits all alike
        for name, est in estimators.items():
            for part, step in (("sample", est.update), ("dynamics", dynamics_only(est))):
                t = measure(cycle(step), repeat=per_round, warmup=20)
                times.setdefault(f"{name}_{part}", []).append(t.median)
    med = {key: float(np.median(v)) * 1e6 for key, v in times.items()}
    results: Dict[str, Any] = {
        "samples": len(measurements),
        **{f"{key}_median_us": value for key, value in med.items()},
        "sample_ratio_mujoco_to_pinocchio": med["mujoco_sample"] / med["pinocchio_sample"],
        "dynamics_ratio_mujoco_to_pinocchio": med["mujoco_dynamics"] / med["pinocchio_dynamics"],
        "max_wrench_difference": agree,
    }
    table = markdown_table(
        ["dynamics library", "estimator sample (µs)", "of which dynamics (µs)", "sample ratio"],
        [
            ["Pinocchio (robot)", med["pinocchio_sample"], med["pinocchio_dynamics"], 1.0],
            [
                "MuJoCo (simulator)",
                med["mujoco_sample"],
                med["mujoco_dynamics"],
                med["mujoco_sample"] / med["pinocchio_sample"],
            ],
        ],
    )
    table += (
        f"\n\n{len(measurements)} recorded samples of the hexapod walking under a push; "
        f"wrench estimates agree to {agree:.1e} N"
    )
    emit(results, table, args.json)
    return 0
