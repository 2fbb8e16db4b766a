"""`hexguide bench loop`: one `GuideController.step`, with a new cloud and without one.

The controller runs at 50 Hz on a 32-line scan of the clustering scene (about 30 obstacles in
view, the user and the cane behind the robot) with clouds at 10 Hz, following a route, MPC at
Z = 20 with m = 10 obstacle rows. Ticks are classified by what ran: a new cloud (body filter,
perception, tracking, prediction, route, MPC), the MPC without a cloud, and a tick that holds the
plan. Beside the loop, the same run times each stage alone on the same inputs (fresh stage
objects, the loop's recorded inputs), so that the loop's own overhead is the difference between
the loop's median and the sum of the stage medians.

`--record FILE.mcap` adds the recorder's cost: the first phase's loop again at the robot's pace
(one tick per 20 ms of wall time, since the writer process works in the time between ticks),
once without and once with a `recording.GuideRecorder`, and the time each tick spends in the
recorder's call.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import time
from typing import Any, Dict, List, Tuple

import numpy as np

from ..controller import GuideConfig, GuideController
from ..perception import BodyFilter, Perception
from ..planning import FCMPC, Route
from ..sim.lidar import Lidar
from ..sim.user import CaneUser
from ..sim.world import World, clustering_scene
from ..tracking import ObstacleTracker
from ._timing import add_output_arguments, emit, markdown_table, measure, summarize

NAME = "loop"
HELP = "one GuideController tick with a new cloud and without, against the sum of its stages"

TARGET_CLOUD_MS = 5.0
TARGET_NO_CLOUD_MS = 1.5
TICK = 0.02
STAGES = ("body_filter", "perception", "tracking", "prediction", "route", "mpc")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=12.0, help="simulated time per phase")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scene")
    parser.add_argument(
        "--record",
        metavar="FILE.mcap",
        default=None,
        help="also run the loop recording into FILE and report the recorder's cost per tick",
    )
    add_output_arguments(parser)


def _scans(seed: int, count: int) -> Tuple[List[np.ndarray], Tuple[float, float, float]]:
    """`count` scans of a standing robot (the LiDAR's noise differs per scan)."""
    pose = (0.0, 0.0, 0.0)
    world = clustering_scene(seed)
    user = CaneUser(pose)
    lidar = Lidar(seed=seed)
    scans = []
    for k in range(count):
        t = 0.1 * k
        shapes = tuple(world.shapes_at(t)) + user.shapes(pose)
        scans.append(lidar.scan(World(statics=shapes), pose))
    return scans, pose


def _run_loop(
    scans: List[np.ndarray],
    pose: Any,
    cloud_phase: int,
    recorder: Any = None,
    paced: bool = False,
) -> Tuple[Dict[str, List[float]], Dict[str, List[Dict[str, float]]], List[Any], int]:
    """Drive a controller; the clouds arrive on ticks `cloud_phase`, +5, ... and the MPC's
    period starts on tick 0; `paced`: one tick per TICK of wall time, as on the robot, instead
    of back to back. Returns wall times and stage timings by kind of tick, the MPC's inputs,
    and the largest number of obstacles given to the planner."""
    config = GuideConfig()
    controller = GuideController(config, route=Route([[0.0, 0.0], [30.0, 0.0]]), recorder=recorder)
    recorded: List[Any] = []
    solve = controller.planner.solve

    def recording(*args: Any) -> Any:
        recorded.append(tuple(np.array(a, copy=True) if a is not None else None for a in args))
        return solve(*args)

    controller.planner.solve = recording  # type: ignore[method-assign]
    walls: Dict[str, List[float]] = {"cloud": [], "mpc": [], "hold": []}
    stages: Dict[str, List[Dict[str, float]]] = {"cloud": [], "mpc": [], "hold": []}
    n_obstacles = 0
    ticks = len(scans) * 5
    warmup = 40
    gc_was_enabled = gc.isenabled()
    gc.disable()
    started = time.perf_counter()
    try:
        for i in range(ticks):
            t = i * TICK
            cloud = scans[i // 5] if i % 5 == cloud_phase else None
            if paced:
                time.sleep(max(0.0, started + t - time.perf_counter()))
            t0 = time.perf_counter()
            _, status = controller.step(t, pose, cloud=cloud, cloud_stamp=t)
            wall = time.perf_counter() - t0
            if i < warmup:
                continue
            n_obstacles = max(n_obstacles, status.n_obstacles)
            kind = "cloud" if "perception" in status.ran else "mpc" if status.mpc_ran else "hold"
            walls[kind].append(wall)
            stages[kind].append(status.timings)
    finally:
        if gc_was_enabled:
            gc.enable()
    return walls, stages, recorded[warmup // 5 :], n_obstacles


def _stage_peers(
    scans: List[np.ndarray], pose: Any, mpc_inputs: List[Any], config: GuideConfig
) -> Dict[str, Any]:
    """Each stage alone on the loop's inputs, fresh objects."""
    body = BodyFilter(config.user)
    filtered = [body(scan, None).points for scan in scans]
    perception = Perception(config.perception)
    ellipses = [perception.process(points, pose).ellipses for points in filtered]
    out: Dict[str, Any] = {}
    raw_scans = itertools.cycle(scans)
    out["body_filter"] = measure(lambda: body(next(raw_scans), None), repeat=100)
    fresh = Perception(config.perception)
    kept_scans = itertools.cycle(filtered)
    out["perception"] = measure(lambda: fresh.process(next(kept_scans), pose), repeat=100)
    tracker = ObstacleTracker(config.tracking)
    frames = enumerate(itertools.cycle(ellipses))
    z = config.mpc.horizon

    def track() -> None:
        k, frame = next(frames)
        tracker.update(0.1 * k, frame)
        tracker.predict(z + 2, config.mpc.dt)

    out["tracking+prediction"] = measure(track, repeat=100, warmup=10)
    planner = FCMPC(config.mpc)
    times = []
    for args in mpc_inputs:
        t0 = time.perf_counter()
        planner.solve(*args)
        times.append(time.perf_counter() - t0)
    out["mpc"] = summarize(times)
    return out


def run(args: argparse.Namespace) -> int:
    count = max(int(args.seconds / 0.1), 20)
    scans, pose = _scans(args.seed, count)
    # clouds on the MPC's ticks (a tick with both), then between them (the MPC alone)
    walls_a, stages_a, inputs, n_obstacles = _run_loop(scans, pose, cloud_phase=0)
    walls_b, stages_b, _, _ = _run_loop(scans, pose, cloud_phase=2)
    config = GuideConfig()
    peers = _stage_peers(scans, pose, inputs, config)

    cloud = summarize(walls_a["cloud"])
    mpc_only = summarize(walls_b["mpc"])
    hold = summarize(walls_a["hold"] + walls_b["hold"])

    def shares(rows: List[Dict[str, float]]) -> Dict[str, float]:
        medians = {s: float(np.median([r.get(s, 0.0) for r in rows])) for s in STAGES}
        total = float(np.median([r["total"] for r in rows]))
        return {s: medians[s] / total for s in STAGES if medians[s] > 0}

    stage_sum = sum(p.median for p in peers.values())
    results: Dict[str, Any] = {
        "obstacles_in_view": n_obstacles,
        "m_max": config.mpc.m_max,
        "horizon": config.mpc.horizon,
        "tick_with_cloud": cloud.to_dict(),
        "tick_mpc_without_cloud": mpc_only.to_dict(),
        "tick_hold": hold.to_dict(),
        "shares_with_cloud": shares(stages_a["cloud"]),
        "shares_mpc_without_cloud": shares(stages_b["mpc"]),
        "stages_alone": {name: timing.to_dict() for name, timing in peers.items()},
        "sum_of_stage_medians": stage_sum,
        "loop_overhead_with_cloud": cloud.median - stage_sum,
        "targets_ms": {"with_cloud": TARGET_CLOUD_MS, "without_cloud": TARGET_NO_CLOUD_MS},
    }
    ms = 1e3
    rows = [
        ["tick with a new cloud", cloud.median * ms, cloud.p99 * ms, TARGET_CLOUD_MS],
        [
            "tick with the MPC, no cloud",
            mpc_only.median * ms,
            mpc_only.p99 * ms,
            TARGET_NO_CLOUD_MS,
        ],
        ["tick holding the plan", hold.median * ms, hold.p99 * ms, TARGET_NO_CLOUD_MS],
    ]
    table = markdown_table(["tick", "median ms", "p99 ms", "target ms"], rows)
    stage_rows = [[name, timing.median * ms] for name, timing in peers.items()]
    stage_rows.append(["sum of the stages", stage_sum * ms])
    stage_rows.append(["loop overhead (tick with cloud - sum)", (cloud.median - stage_sum) * ms])
    table += "\n\n" + markdown_table(["stage alone, same inputs", "median ms"], stage_rows)
    share_rows = [
        [
            s,
            100.0 * results["shares_with_cloud"].get(s, 0.0),
            100.0 * results["shares_mpc_without_cloud"].get(s, 0.0),
        ]
        for s in STAGES
    ]
    table += "\n\n" + markdown_table(["stage", "% of tick with cloud", "% of MPC tick"], share_rows)
    table += (
        f"\n\nobstacles tracked and given to the planner: {n_obstacles} (m_max {config.mpc.m_max})"
    )
    if args.record is not None:
        recorded, table_rows = _recording_cost(scans, pose, args.record)
        results["recording"] = recorded
        table += "\n\n" + markdown_table(
            [
                "tick at 50 Hz (clouds with the MPC)",
                "median ms",
                "p99 ms",
                "median with recorder ms",
                "p99 with recorder ms",
                "record() median ms",
                "record() p99 ms",
            ],
            table_rows,
        )
        table += (
            f"\n\nrecorder: {recorded['ticks_recorded']} ticks into {args.record}, "
            f"{recorded['ticks_dropped']} dropped, at most {recorded['max_pending']} waiting; "
            f"{recorded['file_mb']:.1f} MB; closing (writing the rest) took "
            f"{recorded['close_seconds'] * 1e3:.0f} ms"
        )
    emit(results, table, args.json)
    return 0


def _recording_cost(
    scans: List[np.ndarray], pose: Any, path: str
) -> Tuple[Dict[str, Any], List[List[Any]]]:
    """The first phase's loop at the robot's pace (one tick per 20 ms of wall time), without
    and with a recorder writing into `path`: the tick's wall time in both, and the time the
    tick spends in the recorder's call."""
    import os

    from ..recording import GuideRecorder

    plain, _, _, _ = _run_loop(scans, pose, cloud_phase=0, paced=True)
    recorder = GuideRecorder(path)
    pending = []
    calls: Dict[str, List[float]] = {"cloud": [], "hold": []}
    record = recorder.record

    def watched(controller: Any, command: Any, status: Any, **inputs: Any) -> None:
        t0 = time.perf_counter()
        record(controller, command, status, **inputs)
        kind = "cloud" if "perception" in status.ran else "hold"
        calls[kind].append(time.perf_counter() - t0)
        pending.append(recorder.pending)

    recorder.record = watched  # type: ignore[method-assign]
    walls, _, _, _ = _run_loop(scans, pose, cloud_phase=0, recorder=recorder, paced=True)
    t0 = time.perf_counter()
    recorder.close()
    close_seconds = time.perf_counter() - t0
    rows: List[List[Any]] = []
    out: Dict[str, Any] = {}
    for kind in ("cloud", "hold"):
        without, with_recorder = summarize(plain[kind]), summarize(walls[kind])
        call = summarize(calls[kind][40 // 5 if kind == "cloud" else 32 :])
        rows.append(
            [
                kind,
                without.median * 1e3,
                without.p99 * 1e3,
                with_recorder.median * 1e3,
                with_recorder.p99 * 1e3,
                call.median * 1e3,
                call.p99 * 1e3,
            ]
        )
        out[f"tick_{kind}"] = {
            "without": without.to_dict(),
            "with": with_recorder.to_dict(),
            "record_call": call.to_dict(),
        }
    out.update(
        ticks_recorded=recorder.ticks,
        ticks_dropped=recorder.dropped,
        errors=recorder.errors,
        max_pending=max(pending or [0]),
        close_seconds=close_seconds,
        file_mb=os.path.getsize(path) / 1e6,
    )
    return out, rows
