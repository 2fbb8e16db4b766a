"""`hexguide run SCENARIO`: one seeded trial of a scenario (a built-in name or a YAML file)
through the whole GuideController, its metrics, and on request its figures and animation.

`hexguide run q4` is short for `hexguide run scenario q4`.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any, Dict, List, Tuple

from ..bench._timing import markdown_table

NAME = "scenario"
HELP = "one seeded closed-loop trial of a scenario (built-in name or YAML file)"


def add_override_argument(parser: argparse.ArgumentParser) -> None:
    """`--set KEY=VALUE` (repeatable), read by `hexguide.sim.scenario.config_overrides`."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a configuration key of the scenario, e.g. mpc.barrier=paper (repeatable)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="built-in name (q1..q5, crowd) or a scenario file")
    parser.add_argument("--cbf", default=None, help="CBF variant (default: the scenario's)")
    parser.add_argument("--seed", type=int, default=0, help="trial seed (randomisation)")
    parser.add_argument("--plot", metavar="FILE", help="write the top-down trajectory figure")
    parser.add_argument("--animate", metavar="FILE", help="write an animation (.gif or .mp4)")
    parser.add_argument("--figures", metavar="DIR", help="write every figure into DIR")
    add_override_argument(parser)
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")


def json_ready(value: Any) -> Any:
    """Metrics as strict JSON: infinities as "inf"/"-inf", NaN as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, list):
        return [json_ready(v) for v in value]
    return value


def metrics_table(metrics: Dict[str, Any]) -> str:
    rows: List[List[Any]] = []
    for key, value in metrics.items():
        if isinstance(value, dict):
            value = ", ".join(f"{k} {v * 1e3:.3g} ms" for k, v in value.items())
        rows.append([key, value])
    return markdown_table(["metric", "value"], rows)


def timed_trial(scenario: Any, seed: int, keep_records: bool) -> Tuple[Any, Dict[str, Any]]:
    """Run a trial; its result and metrics, with the real-time factor of this machine."""
    from ..sim.trial import run_trial

    started = time.perf_counter()
    result = run_trial(scenario, seed, keep_records=keep_records)
    wall = time.perf_counter() - started
    metrics = result.metrics.to_dict()
    metrics["real_time_factor"] = result.metrics.duration / wall
    return result, metrics


def run(args: argparse.Namespace) -> int:
    from ..sim import plots
    from ..sim.scenario import config_overrides, load_scenario

    scenario = load_scenario(args.scenario, seed=None)
    if args.overrides:
        scenario = scenario.with_config(config_overrides(args.overrides))
    if args.cbf is not None:
        scenario = scenario.with_cbf(args.cbf)
    want_records = bool(args.plot or args.animate or args.figures)
    result, metrics = timed_trial(scenario, args.seed, want_records)
    title = f"{scenario.name}, {result.cbf}, seed {args.seed}: {result.metrics.cause}"
    written = []
    if want_records:
        assert result.records is not None
        if args.plot:
            written.append(
                plots.trajectory_figure(
                    result.records, result.statics, result.route, args.plot, title
                )
            )
        if args.figures:
            folder = Path(args.figures)
            written.append(
                plots.trajectory_figure(
                    result.records, result.statics, result.route, folder / "trajectory.png", title
                )
            )
            written.append(plots.forces_figure(result.records, folder / "forces.png", title))
            written.append(
                plots.distance_figure({result.cbf: result.records}, folder / "clearance.png", title)
            )
        if args.animate:
            written.append(
                plots.animate(result.records, result.statics, result.route, args.animate)
            )
    if args.json:
        print(json.dumps(json_ready(metrics), indent=2))
    else:
        print(title)
        print(metrics_table(metrics))
        for path in written:
            print(f"wrote {path}")
    return 0 if result.metrics.success else 1
