"""Seeded trials of a scenario under the four CBF variants, as in the paper's Tables III and IV,
on local worker processes or on a Dask distributed cluster.

Each trial is a pure function of (scenario source, seed, variant), so the table is the same, to
the bit, for any number of workers and on any scheduler: results are keyed and sorted by trial,
never by completion order, and the machine-dependent compute times are kept apart from the
outcome.
"""

from __future__ import annotations

import math
import statistics
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

from .scenario import CBF_VARIANTS, load_scenario
from .trial import run_trial

__all__ = ["VARIANT_ORDER", "run_table", "summarise", "trial_job"]

#: Table order: the paper's rows.
VARIANT_ORDER = ("robot-hard", "robot-user-hard", "robot-soft", "robot-user-soft")


def trial_job(job: Tuple[str, int, str, Mapping[str, Any]]) -> Dict[str, Any]:
    """One trial: (scenario name or path, seed, CBF variant, configuration overrides) -> its
    metrics as plain values."""
    source, seed, variant, overrides = job
    scenario = load_scenario(source, seed=None)
    if overrides:
        scenario = scenario.with_config(overrides)
    scenario = scenario.with_cbf(variant)
    result = run_trial(scenario, seed)
    out = result.metrics.to_dict()
    out.update({"scenario": result.scenario, "seed": seed, "cbf": variant})
    return out


def _progress(iterable: Iterable[Any], total: int, label: str) -> Iterable[Any]:
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm ships with the sim extra
        return iterable
    return tqdm(iterable, total=total, desc=label, disable=None, leave=False)


def run_table(
    source: str,
    trials: int,
    workers: int = 1,
    scheduler: Optional[str] = None,
    variants: Sequence[str] = VARIANT_ORDER,
    first_seed: int = 0,
    overrides: Optional[Mapping[str, Any]] = None,
) -> List[Dict[str, Any]]:
    """Every (variant, seed) trial's metrics, sorted by variant then seed; `overrides` are
    merged into the scenario's configuration (`config_overrides`)."""
    for variant in variants:
        if variant not in CBF_VARIANTS:
            raise ValueError(f"variants: unknown CBF variant {variant!r}")
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    extra = dict(overrides or {})
    checked = load_scenario(source, seed=None)  # a bad file fails here, once, with its message
    if extra:
        checked.with_config(extra)  # and so do bad overrides
    jobs = [
        (source, seed, v, extra)
        for v in variants
        for seed in range(first_seed, first_seed + trials)
    ]
    label = f"{source}: {len(jobs)} trials"
    if scheduler is not None:
        from distributed import Client, as_completed

        with Client(scheduler) as client:
            futures = client.map(trial_job, jobs, pure=False)
            results = [f.result() for f in _progress(as_completed(futures), len(jobs), label)]
    elif workers == 1:
        results = [trial_job(job) for job in _progress(jobs, len(jobs), label)]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(_progress(pool.map(trial_job, jobs), len(jobs), label))
    order = {v: i for i, v in enumerate(variants)}
    return sorted(results, key=lambda r: (order[r["cbf"]], r["seed"]))


def summarise(results: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """One row per variant: successes, the failure causes, and the clearance distributions."""
    rows = []
    variants = []
    for r in results:
        if r["cbf"] not in variants:
            variants.append(r["cbf"])
    for variant in variants:
        rs = [r for r in results if r["cbf"] == variant]
        causes: Dict[str, int] = {}
        for r in rs:
            if not r["success"]:
                causes[r["cause"]] = causes.get(r["cause"], 0) + 1
        user = [min(r["min_user_clearance_static"], r["min_user_clearance_moving"]) for r in rs]
        robot = [min(r["min_robot_clearance_static"], r["min_robot_clearance_moving"]) for r in rs]
        finite_goal = [r["time_to_goal"] for r in rs if math.isfinite(r["time_to_goal"])]
        rows.append(
            {
                "cbf": variant,
                "successes": sum(1 for r in rs if r["success"]),
                "trials": len(rs),
                "failures": causes,
                "user_clearance_min": min(user),
                "user_clearance_p10": _quantile(user, 0.1),
                "user_clearance_median": statistics.median(user),
                "robot_clearance_min": min(robot),
                "robot_clearance_median": statistics.median(robot),
                "time_to_goal_median": statistics.median(finite_goal) if finite_goal else math.inf,
                "max_slack_median": statistics.median(r["max_slack"] for r in rs),
                "personal_space_time_mean": statistics.fmean(r["personal_space_time"] for r in rs),
            }
        )
    return rows


def _quantile(values: List[float], q: float) -> float:
    ordered = sorted(values)
    if not ordered:
        return math.nan
    return ordered[min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))]
