"""The smoke suite the robot's architecture runs (under qemu-aarch64 in `make cross-test`, or on
the robot): the installed package imports, then one of each stage on recorded inputs, and every
result is printed as JSON for `compare.py` to hold against the development machine's.

    python tests/smoke/smoke.py OUT.json

Stages: perception on a recorded cloud (`cloud.npy`), one tracker update on its ellipses (after
two frames that confirm the tracks), one FC-MPC solve among the predicted obstacles, and one
`GuideController` tick with the cloud and ten recorded joint samples (`joints.json`), which runs
the wrench estimator on the robot's dynamics (Pinocchio). OSQP runs without its wall-clock
limit. Needs numpy, scipy, osqp, pinocchio and the package: no simulator, no test runner.
"""

from __future__ import annotations

import dataclasses
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any, Dict, List

import numpy as np

HERE = Path(__file__).resolve().parent


def _floats(array: Any) -> List[Any]:
    return np.asarray(array, dtype=np.float64).tolist()


def run() -> Dict[str, Any]:
    started = time.perf_counter()
    import hexguide
    from hexguide.force import Measurement

    out: Dict[str, Any] = {
        "machine": platform.machine(),
        "python": platform.python_version(),
        "hexguide": hexguide.__version__,
        "numpy": np.__version__,
    }
    cloud = np.load(HERE / "cloud.npy")
    pose = (0.0, 0.0, 0.0)
    # No wall-clock limit on OSQP: under emulation every solve would run out of it, and a solve
    # cut short by the clock is not a result two machines can agree on.
    default = hexguide.GuideConfig()
    config = hexguide.GuideConfig(mpc=dataclasses.replace(default.mpc, osqp_time_limit=0.0))

    # Perception on the recorded cloud, the user and the cane removed first.
    kept = hexguide.BodyFilter(config.user)(cloud, 0.0)
    perception = hexguide.Perception(config.perception)
    result = perception.process(kept.points, pose)
    out["perception"] = {
        "n_removed": int(kept.n_removed),
        "n_non_finite": int(result.n_non_finite),
        "n_occupied": int(result.binary.sum()),
        "n_clusters": int(result.n_clusters),
        "n_ellipses": int(result.n_ellipses),
        "labels_sum": int(result.labels.sum()),
        "ellipses": _floats(result.ellipses),
    }

    # The tracker: two frames confirm, the third is the update compared.
    tracker = hexguide.ObstacleTracker(config.tracking)
    for k in range(2):
        tracker.update(0.1 * k, result.ellipses)
    status = tracker.update(0.2, result.ellipses)
    ids, predicted = tracker.predict(steps=config.mpc.horizon, dt=config.mpc.dt)
    out["tracking"] = {
        "n_tracks": len(tracker),
        "reported": len(ids),
        "confirmed": int(status.tracks_confirmed),
        "born": int(status.tracks_born),
        "predicted": _floats(predicted),
    }

    # One FC-MPC solve among the predicted obstacles, following a straight route.
    planner = hexguide.FCMPC(config.mpc)
    route = hexguide.Route([[0.0, 0.0], [6.0, 0.0]])
    reference, _ = route.reference(pose[:2], config.mpc.horizon, config.mpc.dt, 0.4, None)
    solution = planner.solve(np.array(pose), np.zeros(3), reference, predicted, 0.0, np.zeros(3))
    out["mpc"] = {
        "status": solution.status,
        "solver_status": solution.solver_status,
        "command": _floats(solution.command),
        "states": _floats(solution.states),
        "cost": float(solution.cost),
    }

    # One controller tick with the cloud and the recorded joint samples (Pinocchio's dynamics).
    samples = [
        Measurement(**{k: (np.array(v) if isinstance(v, list) else v) for k, v in s.items()})
        for s in json.loads((HERE / "joints.json").read_text())
    ]
    controller = hexguide.GuideController(config, route=route)
    command, tick = controller.step(
        0.0, pose, cloud=cloud, cloud_stamp=0.0, joints=samples, cane_angle=0.0
    )
    out["controller"] = {
        "command": _floats(command),
        "ran": list(tick.ran),
        "dropped": [d.key for d in tick.dropped],
        "watchdogs": list(tick.watchdogs),
        "mpc_status": tick.mpc_status,
        "n_obstacles": int(tick.n_obstacles),
        "wrench": _floats(tick.wrench),
        "v_tgt": _floats(tick.v_tgt),
    }
    out["seconds"] = time.perf_counter() - started
    return out


def main(argv: List[str]) -> int:
    results = run()
    text = json.dumps(results, indent=1)
    if len(argv) > 1:
        Path(argv[1]).write_text(text + "\n")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
