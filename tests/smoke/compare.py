"""Compares two smoke-suite results (`smoke.py`'s JSON): the robot architecture's against the
development machine's. Counts, labels and statuses must be equal; numbers equal within the
stated tolerance of their stage.

    python tests/smoke/compare.py x86.json aarch64.json

Ellipses are compared as shapes (centre and R diag(a^2, b^2) R^T), so that a circle's arbitrary
orientation does not count. Tolerances (absolute, in the value's unit): perception and tracking
1e-9 (the same arithmetic on another instruction set: only summation order and libm differ);
the FC-MPC and the controller's tick 1e-6 (OSQP stops at a residual tolerance, so last-bit
differences in its inputs move its answer within that tolerance, far below it); the wrench
1e-6 N.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any, List

TOLERANCE = {"perception": 1e-9, "tracking": 1e-9, "mpc": 1e-6, "controller": 1e-6}
#: Values that are ellipses (cx, cy, a, b, theta) in their last dimension.
ELLIPSES = ("ellipses", "predicted")


def _as_shapes(value: Any) -> Any:
    """Ellipses as (cx, cy, Sxx, Sxy, Syy), S = R diag(a^2, b^2) R^T: the same ellipse gives the
    same numbers whatever its labelling (a near-circle's theta is arbitrary, docs/design.md)."""
    if isinstance(value, list) and len(value) == 5 and all(isinstance(v, float) for v in value):
        cx, cy, a, b, theta = value
        c, s = math.cos(theta), math.sin(theta)
        return [
            cx,
            cy,
            a * a * c * c + b * b * s * s,
            (a * a - b * b) * c * s,
            a * a * s * s + b * b * c * c,
        ]
    if isinstance(value, list):
        return [_as_shapes(v) for v in value]
    return value


IGNORED = {"machine", "python", "numpy", "seconds"}


def _diff(path: str, a: Any, b: Any, tol: float, out: List[str]) -> float:
    """Appends each difference beyond `tol` to `out`; returns the largest numeric difference."""
    if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or a is None:
        if a != b:
            out.append(f"{path}: {a!r} != {b!r}")
        return 0.0
    if isinstance(a, int) and isinstance(b, int):
        if a != b:
            out.append(f"{path}: {a} != {b}")
        return 0.0
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if math.isnan(a) and math.isnan(b):
            return 0.0
        d = abs(a - b)
        if not d <= tol:
            out.append(f"{path}: {a!r} != {b!r} (|diff| {d:.3g} > {tol:g})")
        return d
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} != {len(b)}")
            return 0.0
        return max(
            [_diff(f"{path}[{i}]", x, y, tol, out) for i, (x, y) in enumerate(zip(a, b))] or [0.0]
        )
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            out.append(f"{path}: keys {sorted(a)} != {sorted(b)}")
            return 0.0
        shaped = {
            k: (_as_shapes(a[k]), _as_shapes(b[k])) if k in ELLIPSES else (a[k], b[k]) for k in a
        }
        return max([_diff(f"{path}.{k}", x, y, tol, out) for k, (x, y) in shaped.items()] or [0.0])
    out.append(f"{path}: {type(a).__name__} != {type(b).__name__}")
    return 0.0


def compare(reference: dict, other: dict) -> List[str]:
    problems: List[str] = []
    for key in sorted(set(reference) | set(other)):
        if key in IGNORED:
            continue
        if key not in reference or key not in other:
            problems.append(f"{key}: missing on one side")
            continue
        tol = TOLERANCE.get(key, 0.0)
        largest = _diff(key, reference[key], other[key], tol, problems)
        print(f"{key:12s} largest difference {largest:.3g} (tolerance {tol:g})")
    return problems


def main(argv: List[str]) -> int:
    if len(argv) != 3:
        print(__doc__)
        return 2
    reference = json.loads(Path(argv[1]).read_text())
    other = json.loads(Path(argv[2]).read_text())
    print(f"{reference['machine']} against {other['machine']}")
    problems = compare(reference, other)
    for line in problems:
        print("DIFFERS", line)
    print(
        "smoke results equal within tolerance" if not problems else f"{len(problems)} differences"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
