"""Regression tests for the hardening issue's reproducers in the route, the force path, the
shared argument checks, the bindings' dtype checks and the command line. Each test is the
issue's one-line reproducer and the behaviour now required of it."""

from __future__ import annotations

import copy
import math
import pickle
import subprocess
import sys
import threading
import time
import tracemalloc

import numpy as np
import pytest

import hexguide as h
from hexguide import _core
from hexguide import _validation as v
from hexguide.force.rls import MAX_DIM
from hexguide.planning.route import MAX_COORDINATE


# ------------------------------------------------------------------ route
def test_route_refuses_coordinates_that_overflow_the_reference():
    with pytest.raises(ValueError, match="waypoints must lie within"):
        h.Route([[0, 0], [1e300, 0]])
    route = h.Route([[0, 0], [MAX_COORDINATE, 0]])  # the bound itself is a valid route
    ref, _ = route.reference([1.0, 0.0], 5, 0.1, 0.4)
    assert np.isfinite(ref).all()
    with pytest.raises(ValueError, match="position must lie within"):
        route.reference([1e300, 0.0], 5, 0.1, 0.4)


def test_route_point_refuses_nan_and_clamps_infinity():
    route = h.Route([[0, 0], [2, 0]])
    with pytest.raises(ValueError, match="s must not be NaN"):
        route.point(math.nan)
    with pytest.raises(ValueError, match="s must not be NaN"):
        route.point([0.5, math.nan])
    np.testing.assert_array_equal(route.point([-math.inf, math.inf]), [[0, 0, 0], [2, 0, 0]])
    with pytest.raises(TypeError, match="s must"):
        route.point("1")


@pytest.mark.parametrize("start", [(1e308, 0.0), (0.0, -1e308), (1e10, 1.0)])
def test_plan_route_far_start_is_a_value_error(start):
    grid = np.zeros((20, 20), dtype=bool)
    with pytest.raises(ValueError, match="start"):
        h.plan_route(grid, (0.0, 0.0), 0.1, start, (1.0, 1.0))


def test_plan_route_tiny_resolution_is_a_value_error_not_overflow():
    grid = np.zeros((20, 20), dtype=bool)
    with pytest.raises(ValueError, match="outside the map"):
        h.plan_route(grid, (0.0, 0.0), 5e-324, (0.5, 0.5), (1.0, 1.0))


def test_astar_unreachable_goal_on_a_large_grid_searches_nothing():
    # the pure-Python search explored the start's two million cells (over 10 s); the region
    # labelling answers before any search (timings: `hexguide bench route`)
    free = np.ones((2000, 2000), dtype=bool)
    free[:, 1000] = False
    path, cost = h.astar(free, (0, 0), (1999, 1999))
    assert path is None and math.isinf(cost)
    for method in ("jps", "astar"):
        path, cost, expanded = _core.route_astar(free, (0, 0), (1999, 1999), method)
        assert path is None and math.isinf(cost) and expanded == 0
    # reachable on open ground: jump point search expands a handful of jump points
    _, cost, expanded = _core.route_astar(np.ones((2000, 2000), dtype=bool), (0, 0), (1999, 1999))
    assert cost == pytest.approx(1999 * math.sqrt(2)) and expanded < 10


def test_astar_start_equals_goal_and_refuses_bad_cells():
    free = np.ones((3, 3), dtype=bool)
    path, cost = h.astar(free, (1, 1), (1, 1))
    assert path.tolist() == [[1, 1]] and cost == 0.0
    with pytest.raises(TypeError, match="start"):
        h.astar(free, (True, 0), (1, 1))
    with pytest.raises(TypeError, match="goal"):
        h.astar(free, (0, 0), 5)
    with pytest.raises(ValueError, match="goal"):
        h.astar(free, (0, 0), (-1, 0))


def test_route_connected_matches_networkx_reachability():
    nx = pytest.importorskip("networkx")
    rng = np.random.default_rng(3)
    for _ in range(30):
        free = rng.random((12, 15)) >= 0.45
        cells = np.argwhere(free)
        if len(cells) < 2:
            continue
        a, b = (tuple(int(c) for c in cells[i]) for i in rng.choice(len(cells), 2, replace=False))
        graph = nx.grid_2d_graph(*free.shape)
        graph.remove_nodes_from([tuple(c) for c in np.argwhere(~free)])
        # 4-connectivity: without corner cutting a diagonal adds no reachability
        assert _core.route_connected(free, a, b) == nx.has_path(graph, a, b)


# ------------------------------------------------------------------ force
def test_force_compliance_refuses_meaningless_mass_and_never_emits_nan():
    with pytest.raises(ValueError, match=r"mass must be in \[0.1, 10000"):
        h.ForceCompliance(h.ForceConfig(mass=5e-324, force_deadband=0))
    with pytest.raises(ValueError, match="yaw_inertia must be in"):
        h.ForceConfig(yaw_inertia=1e300)
    with pytest.raises(ValueError, match=r"window must be in \[1, 10000\]"):
        h.ForceConfig(window=10**9)
    with pytest.raises(ValueError, match="max_velocity entries must be in"):
        h.ForceConfig(max_velocity=(1e300, 1.0, 1.0))
    low = h.ForceConfig.RANGES
    extreme = h.ForceConfig(
        mass=low["mass"][0],
        yaw_inertia=low["yaw_inertia"][0],
        dt=low["dt"][1],
        window=low["window"][1],
        gamma=1.0,
        force_deadband=0.0,
        moment_deadband=0.0,
        max_acceleration=None,
    )
    fc = h.ForceCompliance(extreme)
    for wrench in ([0, 0, 0], [1e308, -1e308, 1e308], [-1e308, 1e308, -1e308], [5e-324] * 3):
        out = fc.update(wrench, velocity=[1e308, -1e308, 0.0])
        assert np.isfinite(out).all()
        assert np.all(np.abs(out) <= np.asarray(extreme.max_velocity))


def test_force_compliance_shared_between_threads_serialises():
    cfg = h.ForceConfig(max_acceleration=None, force_deadband=0.0, moment_deadband=0.0)
    shared = h.ForceCompliance(cfg)
    samples = [[10.0, 0.0, 0.0]] * 400
    errors = []

    def feed() -> None:
        try:
            for w in samples:
                shared.update(w)
        except Exception as error:
            errors.append(error)

    threads = [threading.Thread(target=feed) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    reference = h.ForceCompliance(cfg)
    for w in samples * 4:
        expected = reference.update(w)
    # the same 1600 samples in some interleaving of identical samples: the same result
    np.testing.assert_allclose(shared.velocity, expected, rtol=0, atol=1e-12)


def test_rls_refuses_huge_sizes_before_allocating():
    with pytest.raises(ValueError, match=rf"dim must be <= {MAX_DIM}.*dim x dim"):
        h.RlsEstimator(30000, 0.98)
    with pytest.raises(ValueError, match="dim must be in"):
        _core.RlsEstimator(30000, 0.98)  # the binding checks too, before any conversion
    rls = h.RlsEstimator(1, 0.98)
    with pytest.raises(ValueError, match="H must have at most"):
        rls.update(np.ones((MAX_DIM + 1, 1)), np.ones(MAX_DIM + 1))


def test_rls_large_update_releases_the_gil_and_matches_batch_least_squares():
    n = 300
    rng = np.random.default_rng(0)
    rls = h.RlsEstimator(n, 1.0, initial_covariance=np.eye(n) * 1e6)
    hs = [rng.normal(size=(n, n)) for _ in range(2)]
    truth = rng.normal(size=n)
    ys = [hm @ truth + rng.normal(size=n) * 1e-3 for hm in hs]
    ticks = []
    stop = threading.Event()

    def count() -> None:
        while not stop.is_set():
            ticks.append(time.perf_counter())

    # with a long switch interval, the counter only runs while the update has released the GIL
    old = sys.getswitchinterval()
    sys.setswitchinterval(1.0)
    counter = threading.Thread(target=count)
    try:
        counter.start()
        time.sleep(0.01)
        before = len(ticks)
        started = time.perf_counter()
        for hm, y in zip(hs, ys):
            rls.update(hm, y)
        finished = time.perf_counter()
        during = [t for t in ticks[before:] if started < t < finished]
    finally:
        stop.set()
        counter.join()
        sys.setswitchinterval(old)
    assert len(during) > 0
    # batch weighted least squares with the same prior
    big_h = np.vstack([*hs, np.eye(n) * 1e-3])
    big_y = np.concatenate([*ys, np.zeros(n)])
    batch = np.linalg.lstsq(big_h, big_y, rcond=None)[0]
    np.testing.assert_allclose(rls.estimate, batch, atol=1e-6)


def test_rls_shared_between_threads_gives_the_sequential_result():
    n = 80
    rng = np.random.default_rng(1)
    samples = [(rng.normal(size=(n, n)), rng.normal(size=n)) for _ in range(8)]
    shared = h.RlsEstimator(n, 1.0)
    threads = [
        threading.Thread(target=lambda s=s: [shared.update(*x) for x in s])
        for s in (samples[:4], samples[4:])
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # forgetting 1 makes the result independent of the order of the samples
    reference = h.RlsEstimator(n, 1.0)
    for x in samples:
        reference.update(*x)
    assert shared.accepted == 8
    np.testing.assert_allclose(shared.estimate, reference.estimate, atol=1e-8)


# ------------------------------------------------------------------ validation and dtypes
def test_ragged_lists_name_the_argument():
    with pytest.raises(ValueError, match="waypoints must be a rectangular array"):
        h.Route([[0, 0], [1]])
    with pytest.raises(ValueError, match="wrench must be a rectangular array"):
        h.ForceCompliance().update([[1, 2], [3]])
    with pytest.raises(ValueError, match="cloud must be a rectangular"):
        v.real_array([[1, 2, 3], [4, 5]], "cloud")
    with pytest.raises(TypeError, match="x must hold real numbers"):
        v.real_array([2**80], "x")


def test_perception_ragged_lists_name_the_argument():
    with pytest.raises(ValueError, match="points must be a rectangular array"):
        h.crop_points([[0.0, 0.0, 0.0], [1.0, 2.0]], (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="cloud must be a rectangular array"):
        h.Perception().process([[0.0, 0.0, 0.0], [1.0, 2.0]], (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="elevation must be a rectangular array"):
        h.sobel_gradient([[0.0, 1.0], [1.0]], 0.1)
    with pytest.raises(ValueError, match="gradient must be a rectangular array"):
        h.binarize([[0.0, 1.0]], [[0.0, 1.0], [1.0]], 0.1, 1.0)
    with pytest.raises(ValueError, match="occupancy must be a rectangular array"):
        h.grid_dbscan([[1, 0], [1]])
    with pytest.raises(ValueError, match="labels must be a rectangular array"):
        h.cluster_ellipses([[0, -1], [0]], (0.0, 0.0), 0.1)


def test_output_buffer_dtype_compared_by_value_after_pickle():
    out = pickle.loads(pickle.dumps(np.full((4, 4), 7, dtype=np.int32)))
    assert out.dtype is not np.dtype(np.int32)  # the pickle made a distinct dtype object
    labels = _core.grid_dbscan(np.ones((4, 4), dtype=bool), 1, 3, out=out)
    np.testing.assert_array_equal(out, 0)
    assert labels is not None
    swapped = np.zeros((4, 4), dtype=np.dtype(np.int32).newbyteorder())
    with pytest.raises(TypeError, match="out must have dtype int32"):
        _core.grid_dbscan(np.ones((4, 4), dtype=bool), 1, 3, out=swapped)


# ------------------------------------------------------------------ command line
@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["demo", "--out", "/proc/x"], "/proc/x"),
        (["bench", "force", "--dim", "100000"], "--dim must be in"),
        (["bench", "route", "--size", "2"], "--size must be"),
    ],
)
def test_cli_errors_are_messages_with_exit_status_2(argv, fragment):
    result = subprocess.run(
        [sys.executable, "-m", "hexguide.cli", *argv],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    assert fragment in result.stderr


# ------------------------------------------------------------------ shared objects, ranges, copies


def test_fcmpc_shared_by_two_threads_serialises(run_in_threads):
    m = h.FCMPC()
    r = np.zeros((21, 3))
    results: list = []

    def f() -> None:
        for _ in range(300):
            results.append(m.solve((0, 0, 0), (0.3, 0, 0), r, [[1, 0.5, 0.3, 0.2, 0]]).inputs[0])

    assert run_in_threads(f, 2) == []
    reference = h.FCMPC().solve((0, 0, 0), (0.3, 0, 0), r, [[1, 0.5, 0.3, 0.2, 0]]).inputs[0]
    assert np.isfinite(np.array(results)).all()
    np.testing.assert_allclose(results[0], reference, atol=1e-9)


def test_tracker_shared_by_four_threads_serialises(run_in_threads):
    tracker = h.ObstacleTracker()
    lock = threading.Lock()
    clock = [0.0]

    def f() -> None:
        for _ in range(200):
            with lock:
                clock[0] += 0.1
                t = clock[0]
            tracker.update(t, [[1.0, 2.0, 0.3, 0.2, 0.0]])
            tracker.predict(5, 0.1)

    errors = run_in_threads(f, 4)
    # a late frame is counted, never an error
    assert errors == []


@pytest.mark.parametrize(
    "obstacle",
    [[1, 0, 1e-200, 1e-200, 0], [1, 0, 1e300, 1e300, 0], [1e300, 1e300, 1, 1, 0]],
)
def test_fcmpc_recovers_after_one_extreme_cycle(obstacle):
    m = h.FCMPC()
    r = np.zeros((21, 3))
    try:
        m.solve((0, 0, 0), (0, 0, 0), r, [obstacle])
    except ValueError:
        pass
    m.reset()
    assert m.solve((0, 0, 0), (0.3, 0, 0), r).status == "solved"
    fresh = h.FCMPC()
    try:
        m.solve((0, 0, 0), (0, 0, 0), r, [obstacle])
    except ValueError:
        pass
    statuses = [m.solve((0, 0, 0), (0.3, 0, 0), r).status for _ in range(20)]
    assert statuses.count("solved") >= 19, statuses
    assert fresh.solve((0, 0, 0), (0.3, 0, 0), r).status == "solved"


def test_fcmpc_recovers_after_huge_v_tgt():
    m = h.FCMPC()
    r = np.zeros((21, 3))
    try:
        m.solve((0, 0, 0), (1.7e308, 0, 0), r)
    except ValueError:
        pass
    assert m.solve((0, 0, 0), (0.3, 0, 0), r).status == "solved"


def test_cbf_robot_tiny_axes_is_not_nan():
    try:
        value, grad = h.cbf_robot([0, 0, 0], [1, 0, 1e-200, 1e-200, 0], 0.1)
    except ValueError as error:
        assert "ellipse" in str(error) or "axes" in str(error)
        return
    assert math.isfinite(value) and np.isfinite(grad).all()


def test_rollout_refuses_nan_dt():
    with pytest.raises(ValueError, match="dt"):
        h.rollout((0, 0, 0), np.zeros((3, 3)), float("nan"))


def test_tracker_never_predicts_nan():
    with pytest.raises(ValueError, match="q_jerk"):
        h.TrackerConfig(q_jerk=1e300)
    tracker = h.ObstacleTracker()
    for k in range(4):
        tracker.update(0.1 * k, [[1.0, 0.0, 1.0, 1.0, 0.0]])
    with pytest.raises(ValueError, match="dt"):
        tracker.predict(2, 1e300)
    far = h.ObstacleTracker()
    for k in range(4):
        far.update(0.1 * k, [[1e300, 0.0, 1.0, 1.0, 0.0]])
    assert np.isfinite(far.predict(2, 0.1)[1]).all()


def test_grid_dbscan_refuses_a_huge_grid_before_allocating():
    huge = np.lib.stride_tricks.as_strided(np.zeros(1, dtype=bool), (1 << 16, 1 << 15), (0, 0))
    # numpy reports its buffers to tracemalloc: neither the 8 GiB of labels nor a 2 GiB
    # contiguous copy of the broadcast input may be made before the refusal.
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match="cells"):
            h.grid_dbscan(huge)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20


def test_prediction_pickles_and_copies():
    tracker = h.ObstacleTracker()
    for k in range(4):
        tracker.update(0.1 * k, [[1.0, 0.0, 0.3, 0.2, 0.0]])
    p = tracker.predict(3, 0.1)
    for clone in (pickle.loads(pickle.dumps(p)), copy.copy(p), copy.deepcopy(p)):
        np.testing.assert_array_equal(clone[1], p[1])


def test_cluster_ellipses_accepts_a_pickled_int32_array():
    labels = np.full((6, 6), -1, dtype=np.int32)
    labels[2:4, 2:4] = 0
    ours = h.cluster_ellipses(pickle.loads(pickle.dumps(labels)), (0.0, 0.0), 0.1)
    np.testing.assert_array_equal(ours, h.cluster_ellipses(labels, (0.0, 0.0), 0.1))


def test_separate_planners_in_four_threads_do_not_fall_back(run_in_threads):
    r = np.zeros((21, 3))
    statuses: list = []

    def f() -> None:
        m = h.FCMPC()
        for _ in range(200):
            statuses.append(m.solve((0, 0, 0), (0.3, 0, 0), r, [[1, 0.5, 0.3, 0.2, 0]]).status)

    assert run_in_threads(f, 4) == []
    assert statuses.count("solved") == len(statuses)


def test_force_estimator_refuses_a_model_of_wrong_type():
    pytest.importorskip("mujoco")
    with pytest.raises(TypeError, match="dynamics"):
        h.ForceEstimator(None, 0.0)


def test_grid_dbscan_wide_reach_reads_inside_its_buffers():
    rng = np.random.default_rng(3)
    grid = rng.random((40, 160)) < 0.03
    labels = h.grid_dbscan(grid, 11, 6)
    assert labels.shape == (40, 160)
