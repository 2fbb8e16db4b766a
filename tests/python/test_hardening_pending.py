"""Regression tests of the hardening issue's defects that live in the perception front end and
wait for its rewrite (the local map): each is skipped with the file to change and the fix
needed, and is un-skipped once that fix lands. Each body is the issue's reproducer and the
behaviour required of it."""

from __future__ import annotations

import numpy as np
import pytest

import hexguide as h

PLANNER = "python/hexguide/planning/mpc/planner.py + solver.py"


# ------------------------------------------------------------------ 1. sharing between threads


# ------------------------------------------------------------------ 2. recovery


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
    reason="python/hexguide/perception/point_cloud.py + cpp/src/point_cloud.cpp: crop_points "
    "must refuse a pose beyond 1e9 m (ValueError naming pose); at x = 1e39 float32 points are inf"
)
def test_crop_points_refuses_a_pose_beyond_the_map():
    cloud = np.ones((5, 3), dtype=np.float32)
    with pytest.raises(ValueError, match="pose"):
        h.crop_points(cloud, (1e39, 0.0, 0.0))


# ------------------------------------------------------------------ 5. memory


# ------------------------------------------------------------------ 6. copies and pickles


# ------------------------------------------------------------------ 7. threads and load


# ------------------------------------------------------------------ 8. exception types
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
