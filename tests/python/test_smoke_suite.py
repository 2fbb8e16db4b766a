"""The robot's smoke suite (tests/smoke) on this machine, and its comparison: equal results
pass, a difference beyond a stage's tolerance or in a count fails, and a circle's orientation
(any labelling of the same ellipse) does not count."""

from __future__ import annotations

import copy
import importlib.util
import math
from pathlib import Path

import pytest

SMOKE = Path(__file__).resolve().parents[1] / "smoke"


def _load(name):
    spec = importlib.util.spec_from_file_location(f"smoke_{name}", SMOKE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def results():
    pytest.importorskip("pinocchio")
    return _load("smoke").run()


def test_the_smoke_suite_runs_every_stage(results):
    assert results["perception"]["n_clusters"] > 10
    # a cluster may be covered by several ellipses; the tracker takes each as a detection
    assert results["perception"]["n_ellipses"] >= results["perception"]["n_clusters"]
    assert results["tracking"]["reported"] == results["perception"]["n_ellipses"]
    assert results["mpc"]["status"] == "solved"
    assert results["controller"]["ran"] == [
        "force",
        "body_filter",
        "perception",
        "tracking",
        "prediction",
        "route",
        "mpc",
    ]
    # The push of the recorded joint samples is seen by the estimator (12 N forward).
    assert 8.0 < results["controller"]["wrench"][0] < 16.0


def test_the_comparison_holds_each_stage_to_its_tolerance(results):
    compare = _load("compare").compare
    assert compare(results, copy.deepcopy(results)) == []
    moved = copy.deepcopy(results)
    moved["mpc"]["command"][0] += 1e-7  # within the FC-MPC's 1e-6
    assert compare(results, moved) == []
    moved["mpc"]["command"][0] += 1e-5
    assert len(compare(results, moved)) == 1
    counted = copy.deepcopy(results)
    counted["perception"]["n_clusters"] += 1
    assert len(compare(results, counted)) == 1
    shifted = copy.deepcopy(results)
    shifted["perception"]["ellipses"][0][0] += 1e-8  # beyond perception's 1e-9
    assert len(compare(results, shifted)) == 1


def test_a_circles_orientation_does_not_count(results):
    compare = _load("compare").compare
    circle = [1.0, 2.0, 0.3, 0.3, 0.1]
    a = copy.deepcopy(results)
    b = copy.deepcopy(results)
    a["perception"]["ellipses"][0] = circle
    b["perception"]["ellipses"][0] = [1.0, 2.0, 0.3, 0.3, 0.1 + math.pi / 3]
    assert compare(a, b) == []
    b["perception"]["ellipses"][0] = [1.0, 2.0, 0.3, 0.2, 0.1]  # another shape
    assert compare(a, b)
