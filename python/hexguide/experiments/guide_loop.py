"""`hexguide run guide-loop`: the guide loop in closed loop along a corridor with pedestrians
crossing, clouds with faults, the user on the cane; writes the run's metrics and figures, and
with `--bag DIR` the controller's inputs as a ROS 2 bag that `hexguide replay DIR` runs again.

`--record FILE.mcap` (on every `hexguide run`) records the run for Foxglove.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from typing import Any, List, Optional

from ..controller import GuideConfig, GuideController
from ..planning import Route
from ..recording.session import RecorderTee, active_recorder
from ..sim.closed_loop import ClosedLoop, CloudFaults
from ..sim.world import Box, Cylinder, Pedestrian, World

NAME = "guide-loop"
HELP = "the guide loop along a corridor in the simulator: metrics, figures, optional ROS 2 bag"
ROUTE = ((0.0, 0.0), (12.0, 0.0))
FAULTS = CloudFaults(drop=0.1, delay=0.15, nan=0.1, blank=0.03, very_late=(20, 60))


def corridor() -> World:
    """Boxes and a pole beside the route, two pedestrians crossing it."""
    return World(
        statics=(
            Box((4.0, 1.1), (1.2, 0.6), 0.3, 1.0),
            Cylinder((7.0, -0.8), 0.1, 1.5),
            Box((2.0, -1.6), (3.0, 0.2), 0.0, 1.2),
        ),
        pedestrians=(Pedestrian((5.5, -9.0), (0.0, 0.6)), Pedestrian((9.0, 6.0), (0.0, -0.5))),
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated time")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", default="out/guide-loop", help="directory for metrics and figures")
    parser.add_argument("--bag", default=None, metavar="DIR", help="also write a ROS 2 bag here")
    parser.add_argument(
        "--storage", choices=("sqlite3", "mcap"), default="sqlite3", help="the bag's storage"
    )
    parser.add_argument("--config", default=None, metavar="FILE", help="a YAML configuration")
    parser.add_argument(
        "--deterministic",
        action="store_true",
        help="no OSQP wall-clock limit, so that a replay reproduces the run exactly",
    )


def simulate(
    seconds: float,
    seed: int,
    config: Optional[GuideConfig] = None,
    recorder: Optional[Any] = None,
) -> List[Any]:
    """The run's tick records; `recorder` (e.g. a `recording.Rosbag2Recorder`) is handed to the
    controller."""
    config = config or GuideConfig()
    controller = GuideController(config, route=Route(ROUTE), recorder=recorder)
    loop = ClosedLoop(corridor(), controller, faults=FAULTS, seed=seed)
    return loop.run(seconds)


def run(args: argparse.Namespace) -> int:
    from ..replay import write_run_report

    if args.seconds <= 0:
        raise ValueError(f"seconds must be positive, got {args.seconds}")
    config = GuideConfig() if args.config is None else GuideConfig.from_yaml(args.config)
    if args.deterministic:
        config = dataclasses.replace(
            config, mpc=dataclasses.replace(config.mpc, osqp_time_limit=0.0)
        )
    recorder = None
    if args.bag is not None:
        from ..recording.rosbag2 import Rosbag2Recorder

        recorder = Rosbag2Recorder(args.bag, config.replay, storage=args.storage)
    try:
        # Beside the session's MCAP recording (--record), if there is one.
        records = simulate(
            args.seconds, args.seed, config, RecorderTee(active_recorder(), recorder)
        )
    finally:
        if recorder is not None:
            recorder.close()
    metrics = write_run_report(records, args.out, Route(ROUTE), title="guide loop, corridor")
    print(json.dumps(metrics, indent=2))
    return 0
