"""Fuzzing every public entry point (`hexguide.__all__`) with hypothesis: hostile arguments of
every shape, dtype and layout (non-contiguous, Fortran order, read-only, zero-size), NaN/inf,
extreme and degenerate values, ragged lists, wrong types.

The contract checked: a call either returns or raises ValueError/TypeError (naming what was
wrong is checked in the per-module tests); it never raises anything else, never crashes, and
the outputs the project promises finite (route references, v_tgt, RLS estimates, controller
commands) are finite. In the suite each test runs the `suite` profile's budget; the long run is

    make fuzz-long        # HEXGUIDE_FUZZ_PROFILE=long, 20x the examples per test

with its case count and findings in docs/reliability.md; each finding, once fixed, is a
regression test in test_hardening.py or the module's own test file.
"""

from __future__ import annotations

import math
import os
import warnings
from typing import Any, Callable, Dict, List, Tuple

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import hexguide as h

settings.register_profile(
    "suite", max_examples=25, deadline=None, suppress_health_check=list(HealthCheck)
)
# the long run explores: fresh draws each time, unlike the suite's repeatable ones (conftest.py)
settings.register_profile(
    "long",
    max_examples=500,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=False,
)
PROFILE = settings.get_profile(os.environ.get("HEXGUIDE_FUZZ_PROFILE", "suite"))

EXTREMES = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    5e-324,
    -5e-324,
    1e-200,
    1e300,
    -1e300,
    1.7976931348623157e308,
]
EXTREMES += [math.nan, math.inf, -math.inf]
DTYPES = [np.float64, np.float32, np.float16, np.int32, np.int64, np.uint8, np.bool_, np.complex128]


def _floats() -> st.SearchStrategy:
    return st.one_of(st.sampled_from(EXTREMES), st.floats(allow_nan=True, allow_infinity=True))


@st.composite
def hostile_arrays(draw: Any) -> Any:
    """An array of some shape, dtype and layout, with extreme entries."""
    ndim = draw(st.integers(0, 3))
    shape = tuple(
        draw(st.lists(st.sampled_from([0, 1, 2, 3, 5, 6, 21, 24]), min_size=ndim, max_size=ndim))
    )
    dtype = draw(st.sampled_from(DTYPES))
    if dtype == np.bool_:
        array = draw(hnp.arrays(dtype, shape))
    elif np.issubdtype(dtype, np.integer):
        array = draw(
            hnp.arrays(dtype, shape, elements=st.integers(np.iinfo(dtype).min, np.iinfo(dtype).max))
        )
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            values = draw(hnp.arrays(np.float64, shape, elements=_floats()))
            array = values.astype(dtype)
    layout = draw(st.sampled_from(["c", "fortran", "strided", "readonly"]))
    if layout == "fortran":
        array = np.asfortranarray(array)
    elif layout == "strided" and array.ndim:
        array = np.repeat(array, 2, axis=0)[::2]
    elif layout == "readonly":
        array = array.copy()
        array.flags.writeable = False
    return array


def hostile_values() -> st.SearchStrategy:
    return st.one_of(
        hostile_arrays(),
        _floats(),
        st.integers(-(2**70), 2**70),
        st.sampled_from([None, "x", b"x", True, (), [], [[1, 2], [3]], [1.0, [2.0]], object()]),
        st.lists(_floats(), max_size=6),
        st.tuples(_floats(), _floats(), _floats()),
    )


def _call(fn: Callable[..., Any], *args: Any) -> Any:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return fn(*args)
    except (ValueError, TypeError):
        return None


CALLABLES = sorted(
    n for n in h.__all__ if callable(getattr(h, n)) and n not in ("GuideController",)
)


@pytest.mark.parametrize("name", CALLABLES)
def test_every_entry_point_takes_hostile_arguments(name):
    fn = getattr(h, name)

    @settings(PROFILE)
    @given(st.lists(hostile_values(), max_size=4))
    def check(args: List[Any]) -> None:
        _call(fn, *args)

    check()


# ------------------------------------------------------------------ stateful objects' methods
def _methods() -> Dict[str, Callable[[], Tuple[Any, str]]]:
    return {
        "ForceCompliance.update": lambda: (h.ForceCompliance(), "update"),
        "RlsEstimator.update": lambda: (h.RlsEstimator(3, 0.98), "update"),
        "Route.point": lambda: (h.Route([[0, 0], [3, 0], [3, 2]]), "point"),
        "Route.reference": lambda: (h.Route([[0, 0], [3, 0], [3, 2]]), "reference"),
        "Route.closest": lambda: (h.Route([[0, 0], [3, 0], [3, 2]]), "closest"),
        "FCMPC.solve": lambda: (h.FCMPC(), "solve"),
        "Perception.process": lambda: (h.Perception(), "process"),
        "ObstacleTracker.update": lambda: (h.ObstacleTracker(), "update"),
        "ObstacleTracker.predict": lambda: (h.ObstacleTracker(), "predict"),
        "BodyFilter.__call__": lambda: (h.BodyFilter(), "__call__"),
        "GridDbscan.__call__": lambda: (h.GridDbscan(), "__call__"),
        "GuideController.step": lambda: (h.GuideController(), "step"),
    }


@pytest.mark.parametrize("name", sorted(_methods()))
def test_every_stateful_method_takes_hostile_arguments(name):
    obj, method = _methods()[name]()
    fn = getattr(obj, method)

    @settings(PROFILE)
    @given(st.lists(hostile_values(), max_size=6))
    def check(args: List[Any]) -> None:
        out = _call(fn, *args)
        if name == "GuideController.step" and out is not None:
            assert np.isfinite(out[0]).all()

    check()


# ------------------------------------------------------------------ well-formed but extreme
@settings(PROFILE)
@given(
    st.lists(st.tuples(_floats(), _floats()), min_size=1, max_size=6),
    st.lists(_floats(), min_size=1, max_size=4),
    _floats(),
    _floats(),
)
def test_route_outputs_are_finite_or_refused(waypoints, s, speed, dt):
    try:
        route = h.Route(waypoints)
    except ValueError:
        return
    for call in (
        lambda: route.point(s),
        lambda: route.reference(waypoints[0], 5, dt, speed)[0],
        lambda: route.reference([s[0], s[-1]], 5, 0.1, 0.4)[0],
    ):
        try:
            out = call()
        except (ValueError, TypeError):
            continue
        assert np.isfinite(out).all()


@settings(PROFILE)
@given(
    st.lists(st.tuples(_floats(), _floats(), _floats()), min_size=1, max_size=30),
    st.sampled_from(["history", "zero"]),
    st.floats(0.1, 1e4),
    st.floats(1e-3, 1e4),
)
def test_force_compliance_never_emits_non_finite(wrenches, mode, mass, inertia):
    fc = h.ForceCompliance(
        h.ForceConfig(mass=mass, yaw_inertia=inertia, force_deadband=0.0, initial_velocity=mode)
    )
    for w in wrenches:
        try:
            out = fc.update(w, velocity=w)
        except ValueError:
            continue  # NaN/inf are refused
        assert np.isfinite(out).all()
        assert np.all(np.abs(out) <= np.asarray(fc.config.max_velocity))


@settings(PROFILE)
@given(
    st.integers(1, 6),
    st.lists(st.tuples(_floats(), _floats()), min_size=1, max_size=10),
    st.floats(0.05, 1.0),
)
def test_rls_estimate_stays_finite(dim, samples, forgetting):
    rls = h.RlsEstimator(dim, forgetting)
    for scale, value in samples:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            hm = np.full((2, dim), scale)
            hm[0, 0] = 1.0
            rls.update(hm, np.array([value, value]))
        assert np.isfinite(rls.estimate).all()
        assert np.isfinite(rls.covariance).all()


@settings(PROFILE)
@given(
    hnp.arrays(np.bool_, st.tuples(st.integers(1, 12), st.integers(1, 12))),
    st.tuples(_floats(), _floats()),
    _floats(),
    st.tuples(_floats(), _floats()),
    st.tuples(_floats(), _floats()),
)
def test_plan_route_refuses_or_plans(occupancy, origin, resolution, start, goal):
    try:
        route = h.plan_route(occupancy, origin, resolution, start, goal)
    except (ValueError, TypeError):
        return
    assert np.isfinite(route.waypoints).all()
