"""Regression tests of the hardening issue's defects that live in the planner, the perception
front end, the barrier, the tracker and the force estimator. These wait for the planner and
perception merges (and the force estimator's rewrite): each is skipped with the file to change
and the fix needed, and is un-skipped once that fix lands. Each body is the issue's reproducer
(or the fuzzer's) and the behaviour required of it."""

from __future__ import annotations

import copy
import math
import pickle
import threading

import numpy as np
import pytest

import hexguide as h

PLANNER = "python/hexguide/planning/mpc/planner.py + solver.py"


def _threads(target, count: int) -> list:
    errors: list = []

    def run() -> None:
        try:
            target()
        except Exception as error:
            errors.append(error)

    threads = [threading.Thread(target=run) for _ in range(count)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return errors


# ------------------------------------------------------------------ 1. sharing between threads
@pytest.mark.skip(
    reason=f"{PLANNER}: FCMPC.solve must serialise its calls (a threading.Lock around solve and "
    "reset, OSQP's workspace is not re-entrant); today two threads sharing one FCMPC abort with "
    "'corrupted size vs. prev_size'"
)
def test_fcmpc_shared_by_two_threads_serialises():
    m = h.FCMPC()
    r = np.zeros((21, 3))
    results: list = []

    def f() -> None:
        for _ in range(300):
            results.append(m.solve((0, 0, 0), (0.3, 0, 0), r, [[1, 0.5, 0.3, 0.2, 0]]).inputs[0])

    assert _threads(f, 2) == []
    reference = h.FCMPC().solve((0, 0, 0), (0.3, 0, 0), r, [[1, 0.5, 0.3, 0.2, 0]]).inputs[0]
    assert np.isfinite(np.array(results)).all()
    np.testing.assert_allclose(results[0], reference, atol=1e-9)


@pytest.mark.skip(
    reason="python/hexguide/tracking.py: ObstacleTracker.update/predict/reset must hold a "
    "per-object lock, taken with the GIL released (cpp/src/obstacle_filter.cpp runs without "
    "it); four threads sharing one tracker abort with 'malloc(): corrupted top size' and raise "
    "a spurious 't must increase'"
)
def test_tracker_shared_by_four_threads_serialises():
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

    errors = _threads(f, 4)
    # a late frame is counted, never an error
    assert errors == []


@pytest.mark.skip(
    reason="python/hexguide/perception/stage.py: Perception.process must serialise its calls "
    "(a lock around the whole frame: its grids are the stage's own buffers); shared by threads "
    "it returns wrong results (27 of 120) without an error"
)
def test_perception_shared_by_threads_gives_the_sequential_results():
    from hexguide.sim.lidar import Lidar
    from hexguide.sim.world import clustering_scene

    world = clustering_scene()
    lidar = Lidar(seed=0)
    clouds = [lidar.scan(world, (0.0, 0.0, 0.0)) for _ in range(4)]
    shared = h.Perception()
    expected = [h.Perception().process(c, (0.0, 0.0, 0.0)).ellipses for c in clouds]
    wrong: list = []

    def f() -> None:
        for _ in range(30):
            for cloud, ellipses in zip(clouds, expected):
                got = shared.process(cloud, (0.0, 0.0, 0.0)).ellipses
                if got.shape != ellipses.shape or not np.allclose(got, ellipses, atol=1e-9):
                    wrong.append(1)

    assert _threads(f, 4) == []
    assert wrong == []


# ------------------------------------------------------------------ 2. recovery
@pytest.mark.skip(
    reason=f"{PLANNER}: refuse obstacle axes outside [1e-6, 1e6] m, coordinates beyond 1e9 m and "
    "|v_tgt| beyond the limits with ValueError before OSQP is updated, and on any OSQP error "
    "rebuild the solver (osqp_update_data_mat leaves it 'not quasidefinite' for good)"
)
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


@pytest.mark.skip(
    reason=f"{PLANNER}: v_tgt near 1.7e308 must be refused (ValueError naming v_tgt) or clipped "
    "to the input bounds before it enters q; today it poisons every later cycle"
)
def test_fcmpc_recovers_after_huge_v_tgt():
    m = h.FCMPC()
    r = np.zeros((21, 3))
    try:
        m.solve((0, 0, 0), (1.7e308, 0, 0), r)
    except ValueError:
        pass
    assert m.solve((0, 0, 0), (0.3, 0, 0), r).status == "solved"


# ------------------------------------------------------------------ 3. map coordinates
@pytest.mark.skip(
    reason="python/hexguide/perception/stage.py + cpp/src/point_cloud.cpp: keep world points "
    "relative to the local map's origin in float64 (crop_to_world writes float32 world "
    "coordinates); today 1e5 m puts centres 5.5 cm off, 1e6 m finds 222 obstacles, (5e6, 5e6) "
    "finds none"
)
@pytest.mark.parametrize("offset", [1e5, 1e6, 5e6])
def test_perception_results_do_not_depend_on_the_map_origin(offset):
    from hexguide.sim.lidar import Lidar
    from hexguide.sim.world import clustering_scene

    cloud = Lidar(seed=0).scan(clustering_scene(), (0.0, 0.0, 0.0))
    near = h.Perception().process(cloud, (0.0, 0.0, 0.0)).ellipses
    far = h.Perception().process(cloud, (offset, offset, 0.0)).ellipses
    assert far.shape == near.shape
    order_near = np.lexsort(near[:, :2].T)
    order_far = np.lexsort((far[:, :2] - offset).T)
    np.testing.assert_allclose(far[order_far, :2] - offset, near[order_near, :2], atol=1e-3)


# ------------------------------------------------------------------ 4. silent NaN
@pytest.mark.skip(
    reason="python/hexguide/planning/cbf.py + cpp/src/mpc_cbf.cpp: refuse axes below 1e-6 m "
    "(ValueError naming the ellipse) or clamp them; 1/(a*a) overflows to inf and gives NaN"
)
def test_cbf_robot_tiny_axes_is_not_nan():
    try:
        value, grad = h.cbf_robot([0, 0, 0], [1, 0, 1e-200, 1e-200, 0], 0.1)
    except ValueError as error:
        assert "ellipse" in str(error) or "axes" in str(error)
        return
    assert math.isfinite(value) and np.isfinite(grad).all()


@pytest.mark.skip(
    reason="python/hexguide/planning/mpc/kinematics.py: rollout must check dt with "
    "_validation.positive(dt, 'dt'); a NaN dt passes through into NaN states"
)
def test_rollout_refuses_nan_dt():
    with pytest.raises(ValueError, match="dt"):
        h.rollout((0, 0, 0), np.zeros((3, 3)), float("nan"))


@pytest.mark.skip(
    reason="python/hexguide/tracking.py: refuse detections beyond 1e9 m (drop and count them), "
    "refuse predict's dt beyond a physical bound (e.g. 60 s), and bound TrackerConfig's noise "
    "intensities (q_jerk <= 1e6); each gives NaN centres today"
)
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


@pytest.mark.skip(
    reason="python/hexguide/perception/point_cloud.py + cpp/src/point_cloud.cpp: crop_points "
    "must refuse a pose beyond 1e9 m (ValueError naming pose); at x = 1e39 float32 points are inf"
)
def test_crop_points_refuses_a_pose_beyond_the_map():
    cloud = np.ones((5, 3), dtype=np.float32)
    with pytest.raises(ValueError, match="pose"):
        h.crop_points(cloud, (1e39, 0.0, 0.0))


# ------------------------------------------------------------------ 5. memory
@pytest.mark.skip(
    reason="bindings/grid_dbscan.cpp: check rows * cols against a stated limit (e.g. 2**28 "
    "cells) before output_array allocates the labels; a 2**31-cell grid allocates 8 GiB first"
)
def test_grid_dbscan_refuses_a_huge_grid_before_allocating():
    huge = np.lib.stride_tricks.as_strided(np.zeros(1, dtype=bool), (1 << 16, 1 << 15), (0, 0))
    with pytest.raises(ValueError, match="cells"):
        h.grid_dbscan(huge)


# ------------------------------------------------------------------ 6. copies and pickles
@pytest.mark.skip(
    reason="python/hexguide/tracking.py: Prediction needs __reduce__ (or __getnewargs__) "
    "passing ids, ellipses, velocities and status; pickle, copy and deepcopy fail today with "
    "'__new__() missing 3 required positional arguments'"
)
def test_prediction_pickles_and_copies():
    tracker = h.ObstacleTracker()
    for k in range(4):
        tracker.update(0.1 * k, [[1.0, 0.0, 0.3, 0.2, 0.0]])
    p = tracker.predict(3, 0.1)
    for clone in (pickle.loads(pickle.dumps(p)), copy.copy(p), copy.deepcopy(p)):
        np.testing.assert_array_equal(clone[1], p[1])


@pytest.mark.skip(
    reason="bindings/bounding_ellipse.cpp:37 and bindings/perception.cpp:41: replace "
    "arr.dtype().is(py::dtype::of<T>()) by has_dtype<T>(arr) from bindings/arrays.hpp; a "
    "pickled int32 array is refused with 'labels must have dtype int32, got int32'"
)
def test_cluster_ellipses_accepts_a_pickled_int32_array():
    labels = np.full((6, 6), -1, dtype=np.int32)
    labels[2:4, 2:4] = 0
    ours = h.cluster_ellipses(pickle.loads(pickle.dumps(labels)), (0.0, 0.0), 0.1)
    np.testing.assert_array_equal(ours, h.cluster_ellipses(labels, (0.0, 0.0), 0.1))


# ------------------------------------------------------------------ 7. threads and load
@pytest.mark.skip(
    reason=f"{PLANNER}: with 4 threads on separate planners, 3.3 % of cycles fall back on "
    "OSQP's 10 ms wall-clock limit; the limit must count the solver's CPU time, or the default "
    "rely on the iteration cap (osqp_time_limit=0) with a measured worst case"
)
def test_separate_planners_in_four_threads_do_not_fall_back():
    r = np.zeros((21, 3))
    statuses: list = []

    def f() -> None:
        m = h.FCMPC()
        for _ in range(200):
            statuses.append(m.solve((0, 0, 0), (0.3, 0, 0), r, [[1, 0.5, 0.3, 0.2, 0]]).status)

    assert _threads(f, 4) == []
    assert statuses.count("solved") == len(statuses)


# ------------------------------------------------------------------ 8. exception types
@pytest.mark.skip(
    reason="python/hexguide/perception/stage.py: PerceptionConfig must refuse a resolution "
    "outside a physical range (e.g. [1e-3, 10] m) with ValueError; 5e-324 raises OverflowError"
)
def test_perception_config_tiny_resolution_is_a_value_error():
    with pytest.raises(ValueError, match="resolution"):
        h.PerceptionConfig(resolution=5e-324)


@pytest.mark.skip(
    reason="python/hexguide/perception/{elevation,clustering,ellipse,point_cloud}.py: convert "
    "with _validation.as_numeric_array(value, name) instead of np.asarray, so ragged lists "
    "name the argument"
)
def test_perception_ragged_lists_name_the_argument():
    with pytest.raises(ValueError, match="points"):
        h.crop_points([[0.0, 0.0, 0.0], [1.0, 2.0]], (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="grid"):
        h.sobel_gradient([[0.0, 1.0], [1.0]], 0.1)


# ------------------------------------------------------------------ found by the fuzzing
@pytest.mark.skip(
    reason="python/hexguide/force/estimation.py: ForceEstimator and GeneralisedJacobian must "
    "check that `model` is None or a mujoco.MjModel (TypeError naming model); "
    "ForceEstimator(None, 0.0) raises AttributeError: 'float' object has no attribute 'nv'"
)
def test_force_estimator_refuses_a_model_of_wrong_type():
    pytest.importorskip("mujoco")
    with pytest.raises(TypeError, match="model"):
        h.ForceEstimator(None, 0.0)


@pytest.mark.skip(
    reason="cpp/src/grid_dbscan.cpp window_counts: the running-sum branch (reach > the tap "
    "limit) reads column_sums[x + width] once past the padded array on the last column; update "
    "the sum only while x + 1 < cols. Found by `make sanitize` (AddressSanitizer: "
    "heap-buffer-overflow at grid_dbscan.cpp:61, GridDbscan.WideReachUsesRunningSumsAndWideCounts"
    "); this reproducer aborts under the sanitizer and passes without it"
)
def test_grid_dbscan_wide_reach_reads_inside_its_buffers():
    rng = np.random.default_rng(3)
    grid = rng.random((40, 160)) < 0.03
    labels = h.grid_dbscan(grid, 11, 6)
    assert labels.shape == (40, 160)
