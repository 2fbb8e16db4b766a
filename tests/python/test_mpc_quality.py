"""`hexguide bench mpc-quality` in a short run: the real-time planner against IPOPT on the exact
NLP (the full run, with its 200 instances per variant, is in docs/benchmarks.md)."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout

import pytest

from hexguide.cli import main


def test_short_quality_run_reports_every_variant_and_meets_the_targets():
    pytest.importorskip("casadi")
    out = io.StringIO()
    with redirect_stdout(out):
        code = main(["bench", "mpc-quality", "--instances", "4", "--seed", "7", "--json"])
    assert code == 0
    doc = json.loads(out.getvalue())
    rows = {r["variant"]: r for r in doc["variants"]}
    assert set(rows) == {"robot/hard", "robot/soft", "robot_user/hard", "robot_user/soft"}
    for name, r in rows.items():
        assert r["instances"] == 4 and r["tried"] >= 4
        # cold from rest and after three closed-loop cycles, against IPOPT in the same basin
        assert r["cold"]["median"] <= 0.05, name
        assert r["closed_loop"]["median"] <= 0.01, name
        # the best IPOPT plan can only be as good or better than the one in the same basin
        assert r["closed_loop_vs_best"]["median"] >= r["closed_loop"]["median"] - 1e-12
        # the planner only falls back where IPOPT finds no feasible plan either
        assert r["fallbacks_feasible_all_tried"] == 0, r["fallback_reasons"]
        assert sum(r["found_by"].values()) == 4 * 4  # four cycles per instance
        if name.endswith("/hard"):
            assert r["violation"] <= 1e-3, name
        else:
            assert r["violation"] == 0.0
    assert set(doc["targets"]) == {
        "closed-loop p90 gap <= 1 %",
        "cold median gap <= 5 %",
        "hard exact barriers held to 1 mm",
        "no fallback where IPOPT finds a plan",
    }


def test_quality_run_refuses_no_instances(capsys):
    assert main(["bench", "mpc-quality", "--instances", "0"]) == 2
    assert "--instances must be >= 1" in capsys.readouterr().err


def test_quality_run_is_the_same_on_two_workers():
    pytest.importorskip("casadi")
    from concurrent.futures import ProcessPoolExecutor

    from hexguide.bench.mpc_quality import run_variant

    alone = run_variant("robot", "soft", 2, 11)
    with ProcessPoolExecutor(max_workers=2) as pool:
        shared = run_variant("robot", "soft", 2, 11, pool=pool, workers=2)
    for doc in (alone, shared):  # CPU times are the machine's, not the planner's
        for key in ("cold_cpu_ms", "warm_cpu_ms"):
            doc.pop(key)
        for r in doc["results"]:
            r.pop("cycle_cpu_ms")
    assert alone == shared
    assert main(["bench", "mpc-quality", "--workers", "0"]) == 2
