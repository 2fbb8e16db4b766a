#!/usr/bin/env python3
"""Checks that two builds of the perception front end give the same results, field by field.

    scripts/compare_perception.py --old /work/wt-speed-base --new . [--scenes 40 --scans 12]

Both trees' `python/` packages (each with its extension built in place) process the same scans
in separate processes: the benchmark's 20 scans of the clustering scene (`hexguide bench
perception`), passed twice through a stage per grid size (150, 300, 450, 900 cells a side), and
the scans of `--scenes` scenes of the scene suite from MuJoCo's ray caster (as `hexguide run
perception-scenes` makes them), at 5 cm and 1.67 cm cells. Every frame's PerceptionResult is
compared: the arrays byte for byte (NaNs included), the scalars and the map's counters exactly;
only the stage timings are left out. Exit status 0 when everything matches.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

FIELDS_ARRAYS = (
    "ellipses",
    "ellipse_clusters",
    "ellipse_cells",
    "ellipse_structure",
    "elevation",
    "height",
    "binary",
    "labels",
)
FIELDS_SCALARS = (
    "origin",
    "resolution",
    "n_points",
    "n_non_finite",
    "n_kept",
    "n_history",
    "n_clusters",
    "max_ellipses",
    "cap_reached",
    "n_dropped",
    "n_over_ratio",
)
BENCH_SIZES = (150, 300, 450, 900)
SCENE_RESOLUTIONS = (0.05, 15.0 / 900)


def _scans(path: Path, scenes: int, scans: int) -> None:
    """Writes the scans both builds process (the simulators do not depend on the build)."""
    import numpy as np

    from hexguide.bench.perception import _frames
    from hexguide.experiments.perception_scenes import scene_scans
    from hexguide.sim.scene_suite import make_scene

    data = {}
    frames = _frames(0)
    data["bench_clouds"] = np.stack([c for c, _ in frames])
    data["bench_poses"] = np.array([p for _, p in frames], dtype=np.float64)
    for seed in range(scenes):
        scene = make_scene(seed)
        poses = []
        for k, (_, pose, scan) in enumerate(scene_scans(scene, seed, scans)):
            data[f"s{seed}_c{k}"] = np.asarray(scan.points)
            poses.append(pose)
        data[f"s{seed}_poses"] = np.array(poses, dtype=np.float64)
        data[f"s{seed}_height"] = np.array(scene.sensor.mount_height)
    np.savez(path, **data)


def _digest(result) -> dict:
    import numpy as np

    out = {}
    for name in FIELDS_ARRAYS:
        a = np.ascontiguousarray(getattr(result, name))
        out[name] = (a.dtype.str, a.shape, hashlib.sha256(a.tobytes()).hexdigest())
    for name in FIELDS_SCALARS:
        out[name] = getattr(result, name)
    out["map_stats"] = dict(result.map_stats)
    out["n_ellipses"] = result.n_ellipses
    return out


def _dump(scans: Path, out: Path, scenes: int, scan_count: int) -> None:
    import numpy as np

    from hexguide.perception.stage import Perception, PerceptionConfig

    data = np.load(scans)
    frames = {}
    clouds, poses = data["bench_clouds"], data["bench_poses"]
    for n in BENCH_SIZES:
        stage = Perception(PerceptionConfig(resolution=15.0 / n))
        for k in range(2 * len(clouds)):
            result = stage.process(clouds[k % len(clouds)], tuple(poses[k % len(clouds)]))
            frames[("bench", n, k)] = _digest(result)
    for res in SCENE_RESOLUTIONS:
        for seed in range(scenes):
            config = PerceptionConfig(resolution=res, sensor_height=float(data[f"s{seed}_height"]))
            stage = Perception(config)
            scene_poses = data[f"s{seed}_poses"]
            for k in range(scan_count):
                result = stage.process(data[f"s{seed}_c{k}"], tuple(scene_poses[k]))
                frames[("scene", round(res, 5), seed, k)] = _digest(result)
    with open(out, "wb") as f:
        pickle.dump(frames, f)


def _run(tree: Path, *args: str) -> None:
    env = dict(os.environ, PYTHONPATH=str(tree / "python"))
    subprocess.run([sys.executable, __file__, *args], env=env, check=True, cwd=tree)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, help="tree of the reference build")
    parser.add_argument("--new", type=Path, help="tree of the build under test")
    parser.add_argument("--scenes", type=int, default=40)
    parser.add_argument("--scans", type=int, default=12)
    parser.add_argument("--_scans", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--_dump", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._dump is not None:
        _dump(args._scans, args._dump, args.scenes, args.scans)
        return 0
    if args._scans is not None:
        _scans(args._scans, args.scenes, args.scans)
        return 0
    if args.old is None or args.new is None:
        parser.error("--old and --new are required")
    with tempfile.TemporaryDirectory() as tmp:
        scans = Path(tmp) / "scans.npz"
        common = ["--scenes", str(args.scenes), "--scans", str(args.scans), "--_scans", str(scans)]
        _run(args.old.resolve(), *common)
        dumps = {}
        for name, tree in (("old", args.old), ("new", args.new)):
            path = Path(tmp) / f"{name}.pkl"
            _run(tree.resolve(), *common, "--_dump", str(path))
            with open(path, "rb") as f:
                dumps[name] = pickle.load(f)
    old, new = dumps["old"], dumps["new"]
    mismatches = 0
    for key in sorted(set(old) | set(new), key=str):
        if key not in old or key not in new:
            print(f"{key}: missing in {'new' if key in old else 'old'}")
            mismatches += 1
            continue
        for field in old[key]:
            if old[key][field] != new[key][field]:
                print(f"{key}: {field} differs: {old[key][field]} vs {new[key][field]}")
                mismatches += 1
    frames = len(old)
    ellipses = sum(d["n_ellipses"] for d in old.values())
    print(
        f"{frames} frames ({ellipses} ellipses) compared, "
        f"{len(FIELDS_ARRAYS) + len(FIELDS_SCALARS) + 1} fields each: "
        + ("all identical" if mismatches == 0 else f"{mismatches} differences")
    )
    return 0 if mismatches == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
