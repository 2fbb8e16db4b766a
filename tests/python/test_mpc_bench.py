"""`hexguide bench mpc` runs end to end and reports every case of its grid."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout

import pytest

from hexguide.cli import main


def test_bench_quick_json():
    pytest.importorskip("casadi")
    out = io.StringIO()
    with redirect_stdout(out):
        code = main(["bench", "mpc", "--quick", "--cycles", "8", "--ipopt-cycles", "2", "--json"])
    assert code == 0
    doc = json.loads(out.getvalue())
    cases = doc["cases"]
    assert len(cases) == 2 * 2 * 4  # Z in {10, 20} x m in {0, 10} x 4 variants
    assert {c["variant"] for c in cases} == {
        "robot/hard",
        "robot/soft",
        "robot_user/hard",
        "robot_user/soft",
    }
    for case in cases:
        assert case["ours"]["samples"] == 8 - 3  # the warm-up cycles are not timed
        assert 0 < case["ours"]["median"] <= case["ours"]["p99"]
        assert case["ipopt"]["samples"] == 2
        assert case["speedup"] == pytest.approx(case["ipopt"]["median"] / case["ours"]["median"])
    assert doc["target"]["horizon"] == 20 and doc["target"]["m"] == 10
