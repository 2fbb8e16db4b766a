"""Timing and reporting shared by the benchmarks."""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import time
from dataclasses import asdict, dataclass
from typing import Any, Callable, Dict, List, Optional, Sequence


@dataclass(frozen=True)
class Timing:
    """Wall-clock statistics of repeated calls, in seconds."""

    median: float
    mean: float
    std: float
    p99: float
    minimum: float
    samples: int

    def to_dict(self) -> Dict[str, float]:
        return asdict(self)


def measure(
    call: Callable[[], Any],
    repeat: int = 30,
    warmup: int = 3,
    min_time: float = 0.0,
    max_time: float = float("inf"),
) -> Timing:
    """Time `call()`; runs at least `repeat` times (and at least `min_time` seconds) after
    `warmup` calls, stopping early after `max_time` seconds. GC is paused while timing."""
    for _ in range(warmup):
        call()
    times: List[float] = []
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        started = time.perf_counter()
        while True:
            t0 = time.perf_counter()
            call()
            times.append(time.perf_counter() - t0)
            elapsed = time.perf_counter() - started
            if elapsed >= max_time:
                break
            if len(times) >= repeat and elapsed >= min_time:
                break
    finally:
        if gc_was_enabled:
            gc.enable()
    return summarize(times)


def summarize(times: Sequence[float]) -> Timing:
    ordered = sorted(times)
    p99_index = min(len(ordered) - 1, round(0.99 * (len(ordered) - 1)))
    return Timing(
        median=statistics.median(ordered),
        mean=statistics.fmean(ordered),
        std=statistics.pstdev(ordered) if len(ordered) > 1 else 0.0,
        p99=ordered[p99_index],
        minimum=ordered[0],
        samples=len(ordered),
    )


def add_output_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print results as JSON")


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    def cell(value: Any) -> str:
        if isinstance(value, float):
            return f"{value:.4g}"
        return str(value)

    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def emit(results: Dict[str, Any], table: str, as_json: bool, stream: Optional[Any] = None) -> None:
    """Print either the JSON document or the human-readable table."""
    out = stream or sys.stdout
    if as_json:
        json.dump(results, out, indent=2, default=float)
        out.write("\n")
    else:
        out.write(table + "\n")
