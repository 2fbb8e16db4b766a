"""`hexguide bench force`: one RLS update of the hexapod's size (24 unknowns, 24x24 J^T).

The peer is the same covariance-form update (mended eqs. 6-8) written with numpy/scipy,
timed in the same run on the same samples.
"""

from __future__ import annotations

import argparse
from typing import Any, Dict

import numpy as np
import scipy.linalg

from ._timing import add_output_arguments, emit, markdown_table, measure

NAME = "force"
HELP = "RLS wrench-estimator update (24 unknowns, 24x24 regressor) vs a numpy peer"
TARGET_US = 20.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dim", type=int, default=24, help="unknowns and measurement size")
    parser.add_argument("--repeat", type=int, default=20000, help="timed calls per variant")
    parser.add_argument("--seed", type=int, default=0)
    add_output_arguments(parser)


class NumpyRls:
    """The mended RLS update in numpy/scipy, the benchmark's peer."""

    def __init__(self, dim: int, alpha: float, weight: np.ndarray) -> None:
        self.alpha = alpha
        self.weight_inv = np.linalg.inv(weight)
        self.x = np.zeros(dim)
        self.P = np.eye(dim)

    def update(self, H: np.ndarray, y: np.ndarray) -> np.ndarray:
        pht = self.P @ H.T
        s = H @ pht + self.alpha * self.weight_inv
        factor = scipy.linalg.cho_factor(s, lower=True, check_finite=False)
        gain = scipy.linalg.cho_solve(factor, pht.T, check_finite=False).T
        self.x = self.x + gain @ (y - H @ self.x)
        p = (self.P - gain @ pht.T) / self.alpha
        self.P = 0.5 * (p + p.T)
        return self.x


def run(args: argparse.Namespace) -> int:
    from ..force import RlsEstimator
    from ..force.rls import MAX_DIM

    n = int(args.dim)
    if not 1 <= n <= MAX_DIM:
        raise ValueError(f"--dim must be in [1, {MAX_DIM}], got {n}")
    rng = np.random.default_rng(args.seed)
    pool = [rng.normal(size=(n, n)) for _ in range(64)]
    truth = rng.normal(size=n) * 10.0
    ys = [h @ truth + rng.normal(size=n) * 0.1 for h in pool]
    weight = np.eye(n) * 4.0
    ours = RlsEstimator(n, 0.98, weight=weight)
    peer = NumpyRls(n, 0.98, weight)

    def cycle(estimator: Any) -> Any:
        state = {"i": 0}

        def call() -> None:
            i = state["i"] = (state["i"] + 1) % len(pool)
            estimator.update(pool[i], ys[i])

        return call

    # Interleave the two in rounds so slow phases of a shared machine hit both alike.
    rounds = 5
    per_round = max(1, int(args.repeat) // rounds)
    times: Dict[str, list] = {"hexguide": [], "numpy": []}
    for _ in range(rounds):
        for name, est in (("hexguide", ours), ("numpy", peer)):
            t = measure(cycle(est), repeat=per_round, warmup=50)
            times[name].append(t.median)
    med_ours = float(np.median(times["hexguide"]))
    med_peer = float(np.median(times["numpy"]))
    agree = float(np.max(np.abs(ours.estimate - peer.x)) / np.max(np.abs(peer.x)))
    results: Dict[str, Any] = {
        "dim": n,
        "hexguide_median_us": med_ours * 1e6,
        "numpy_median_us": med_peer * 1e6,
        "speedup": med_peer / med_ours,
        "target_us": TARGET_US,
        "within_target": med_ours * 1e6 <= TARGET_US,
        "max_relative_difference": agree,
    }
    table = markdown_table(
        ["implementation", "median per update (µs)", "ratio to hexguide"],
        [
            ["hexguide.RlsEstimator (C++)", med_ours * 1e6, 1.0],
            ["numpy/scipy, same update", med_peer * 1e6, med_peer / med_ours],
        ],
    )
    table += (
        f"\n\ndim {n}; target <= {TARGET_US:g} µs: "
        f"{'met' if results['within_target'] else 'NOT met'}; "
        f"estimates agree to {agree:.1e} relative"
    )
    emit(results, table, args.json)
    return 0
