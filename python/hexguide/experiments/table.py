"""`hexguide table SCENARIO`: the success table of the four CBF variants on the same seeded
trials (the paper's Tables III and IV). Not a `run` experiment: the CLI calls it directly."""

from __future__ import annotations

import argparse
import json
import sys
import time

from ..bench._timing import markdown_table
from ..sim.scenario import config_overrides
from ..sim.table import VARIANT_ORDER, run_table, summarise
from .scenario import json_ready

_LABELS = {
    "robot-hard": "robot-only (hard constraint)",
    "robot-user-hard": "robot-user (hard constraint)",
    "robot-soft": "robot-only (soft constraint)",
    "robot-user-soft": "robot-user (soft constraint)",
}


def run(args: argparse.Namespace) -> int:
    variants = tuple(args.cbf) if args.cbf else VARIANT_ORDER
    started = time.perf_counter()
    results = run_table(
        args.scenario,
        args.trials,
        args.workers,
        args.scheduler,
        variants,
        args.first_seed,
        config_overrides(args.overrides),
    )
    wall = time.perf_counter() - started
    rows = summarise(results)
    if args.json:
        print(json.dumps(json_ready({"summary": rows, "trials": results}), indent=2))
        return 0
    table = markdown_table(
        ["CBFs", "success rate", "failures", "user clearance min / p10 / median (m)"],
        [
            [
                _LABELS.get(r["cbf"], r["cbf"]),
                f"{100.0 * r['successes'] / r['trials']:.1f}% ({r['successes']}/{r['trials']})",
                ", ".join(f"{k} {v}" for k, v in sorted(r["failures"].items())) or "-",
                f"{r['user_clearance_min']:.2f} / {r['user_clearance_p10']:.2f} / "
                f"{r['user_clearance_median']:.2f}",
            ]
            for r in rows
        ],
    )
    print(table)
    simulated = sum(r["duration"] for r in results)
    print(
        f"\n{len(results)} trials, {simulated:.0f} s simulated in {wall:.0f} s "
        f"({args.workers if args.scheduler is None else 'dask'} workers)",
        file=sys.stderr,
    )
    return 0
