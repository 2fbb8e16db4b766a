"""Minimum bounding ellipses: containment, analytic cases, and minimality against an NLP solver."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.optimize import minimize
from scipy.spatial import ConvexHull

import hexguide
from hexguide import _core
from hexguide.perception.clustering import grid_dbscan
from hexguide.planning.cbf import ellipse_signed_distance

CONTAIN = 1e-9  # relative slack allowed on (p - c)^T A (p - c) <= 1
AREA = 1e-3  # minimum area to within 0.1 %


def levels(ellipse, points: NDArray[np.float64]) -> NDArray[np.float64]:
    cx, cy, a, b, theta = ellipse
    c, s = math.cos(theta), math.sin(theta)
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    return ((c * dx + s * dy) / a) ** 2 + ((c * dy - s * dx) / b) ** 2


def area(ellipse) -> float:
    return math.pi * ellipse[2] * ellipse[3]


def assert_valid(ellipse) -> None:
    _, _, a, b, theta = ellipse
    assert all(math.isfinite(v) for v in ellipse)
    assert a >= b > 0
    assert -math.pi / 2 < theta <= math.pi / 2


def reference_area(points: NDArray[np.float64]) -> float:
    """Minimum enclosing ellipse area by SLSQP on the convex form {x : |B x + d| <= 1}.

    B symmetric positive definite; minimise -log det B. The solution is scaled to be exactly
    feasible, so the returned area is an upper bound on the true minimum.
    """
    hull = points[ConvexHull(points).vertices]
    centre = hull.mean(axis=0)
    scale = np.abs(hull - centre).max()
    q = (hull - centre) / scale
    radius = 1.01 * np.linalg.norm(q, axis=1).max()

    def symmetric(z):
        return np.array([[z[0], z[1]], [z[1], z[2]]]), z[3:]

    def cholesky(z):
        lower = np.array([[z[0], 0.0], [z[1], z[2]]])
        return lower @ lower.T, z[3:]

    B, d = _slsqp(q, symmetric, np.array([1.0 / radius, 0.0, 1.0 / radius, 0.0, 0.0]))
    if np.linalg.eigvalsh(B).min() <= 0.0:
        # SLSQP stepped out of the positive definite cone (it does, rarely, on thin hulls): the
        # same problem again with B = L L' (L lower triangular), which never leaves it
        root = 1.0 / math.sqrt(radius)
        B, d = _slsqp(q, cholesky, np.array([root, 0.0, root, 0.0, 0.0]))
    worst = math.sqrt(np.max(np.sum((q @ B + d) ** 2, axis=1)))
    det = np.linalg.det(B / worst)
    assert det > 0
    return math.pi / det * scale * scale


def _slsqp(q: NDArray[np.float64], unpack, z0: NDArray[np.float64]):
    """min -log det B subject to |q B + d| <= 1 over z, with (B, d) = unpack(z)."""

    def objective(z):
        B, _ = unpack(z)
        return -math.log(max(B[0, 0] * B[1, 1] - B[0, 1] * B[1, 0], 1e-300))

    def constraints(z):
        B, d = unpack(z)
        r = q @ B + d
        return 1.0 - np.sum(r * r, axis=1)

    result = minimize(
        objective,
        z0,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": constraints}],
        options={"ftol": 1e-14, "maxiter": 1000},
    )
    return unpack(result.x)


def cell_corners(cells: NDArray[np.int64], origin, res: float) -> NDArray[np.float64]:
    iy, ix = cells[:, 0], cells[:, 1]
    corners = [
        np.c_[origin[0] + (ix + dx) * res, origin[1] + (iy + dy) * res]
        for dx in (0, 1)
        for dy in (0, 1)
    ]
    return np.concatenate(corners)


# --- analytic cases ----------------------------------------------------------------------------


def test_one_cell_is_the_circumscribed_circle():
    labels = np.full((4, 5), -1, dtype=np.int32)
    labels[2, 3] = 0
    (e,) = hexguide.cluster_ellipses(labels, (1.0, -2.0), 0.1)
    assert_valid(e)
    np.testing.assert_allclose(e[:4], [1.35, -1.75, 0.1 / math.sqrt(2), 0.1 / math.sqrt(2)], 1e-9)


@pytest.mark.parametrize("vertical", [False, True])
@pytest.mark.parametrize("n", [2, 3, 17, 150])
def test_straight_line_of_cells(n, vertical):
    # The minimum ellipse of a w x h rectangle has semi-axes w / sqrt(2) and h / sqrt(2).
    res = 0.05
    labels = np.full((n + 2, n + 2), -1, dtype=np.int32)
    if vertical:
        labels[1 : n + 1, 2] = 0
    else:
        labels[2, 1 : n + 1] = 0
    (e,) = hexguide.cluster_ellipses(labels, (0.0, 0.0), res)
    assert_valid(e)
    np.testing.assert_allclose([e[2], e[3]], [n * res / math.sqrt(2), res / math.sqrt(2)], 1e-8)
    assert e[4] == pytest.approx(math.pi / 2 if vertical else 0.0, abs=1e-9)
    centre = (2.5 * res, (1 + n / 2) * res) if vertical else ((1 + n / 2) * res, 2.5 * res)
    np.testing.assert_allclose(e[:2], centre, atol=1e-12)


def test_triangle_gives_steiner_circumellipse():
    # The minimum ellipse of a triangle is its Steiner circumellipse, area 4 pi / (3 sqrt 3)
    # times the triangle's, centred at the centroid.
    tri = np.array([[0.0, 0.0], [3.0, 0.5], [1.0, 2.0]])
    e = hexguide.min_bounding_ellipse(tri)
    assert_valid(e)
    (ux, uy), (vx, vy) = tri[1] - tri[0], tri[2] - tri[0]
    tri_area = 0.5 * abs(ux * vy - uy * vx)
    assert area(e) == pytest.approx(4 * math.pi / (3 * math.sqrt(3)) * tri_area, rel=1e-9)
    np.testing.assert_allclose(e[:2], tri.mean(axis=0), atol=1e-9)
    np.testing.assert_allclose(levels(e, tri), 1.0, atol=1e-9)


def test_rotated_rectangle():
    w, h, yaw = 3.0, 1.0, 0.6
    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[x, y] for x in (-w / 2, w / 2) for y in (-h / 2, h / 2)])
    corners = corners @ np.array([[c, s], [-s, c]]) + [5.0, -1.0]
    e = hexguide.min_bounding_ellipse(corners)
    np.testing.assert_allclose(e, [5.0, -1.0, w / math.sqrt(2), h / math.sqrt(2), yaw], atol=1e-9)


# --- containment and minimality ----------------------------------------------------------------


@st.composite
def clusters(draw):
    """A random label grid with a few clusters (via grid DBSCAN of a random grid)."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    rows, cols = draw(st.integers(1, 30)), draw(st.integers(1, 30))
    grid = rng.random((rows, cols)) < draw(st.floats(0.05, 0.9))
    grid[rng.integers(rows), rng.integers(cols)] = True
    k = draw(st.integers(1, 3))
    return hexguide.grid_dbscan(grid, k=k, min_pts=1)


@settings(max_examples=100, deadline=None)
@given(
    labels=clusters(),
    origin=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    res=st.floats(0.01, 0.5),
)
def test_cluster_ellipses_contain_every_corner_and_are_minimal(labels, origin, res):
    ellipses = hexguide.cluster_ellipses(labels, origin, res)
    n = int(labels.max()) + 1
    assert ellipses.shape == (n, 5) and ellipses.dtype == np.float64
    for j in range(n):
        e = tuple(ellipses[j])
        assert_valid(e)
        corners = cell_corners(np.argwhere(labels == j), origin, res)
        assert levels(e, corners).max() <= 1.0 + CONTAIN
        # A minimum ellipse touches at least three of the points.
        assert np.sum(levels(e, corners) >= 1.0 - 1e-6) >= 3
        ref = reference_area(corners)
        assert area(e) == pytest.approx(ref, rel=AREA)
        assert area(e) <= ref * (1 + 1e-7)  # never worse than the solver's feasible optimum


@settings(max_examples=100, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(3, 200),
    aspect=st.floats(1.0, 50.0),
    offset=st.floats(-1e3, 1e3),
)
@example(seed=2215, n=80, aspect=31.0, offset=1.0)  # once stalled polishing a settled support
def test_point_sets_are_contained_and_minimal(seed, n, aspect, offset):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(n, 2)) * [aspect, 1.0]
    yaw = rng.uniform(-math.pi, math.pi)
    c, s = math.cos(yaw), math.sin(yaw)
    points = points @ np.array([[c, s], [-s, c]]) + offset
    e = hexguide.min_bounding_ellipse(points)
    assert_valid(e)
    assert levels(e, points).max() <= 1.0 + CONTAIN
    ref = reference_area(points)
    assert area(e) == pytest.approx(ref, rel=AREA)
    assert area(e) <= ref * (1 + 1e-7)


@pytest.mark.parametrize("noise", [1e-3, 1e-5, 1e-6, 1e-8, 1e-12])
def test_nearly_collinear_points_are_contained_or_rejected(noise):
    rng = np.random.default_rng(0)
    x = rng.uniform(-10, 10, 50)
    points = np.c_[x, 0.3 * x + noise * rng.normal(size=50)]
    try:
        e = hexguide.min_bounding_ellipse(points)
    except ValueError as error:
        assert "collinear" in str(error)
        assert noise < 1e-6  # only slivers thinner than ~1e-6 are refused
        return
    assert_valid(e)
    assert levels(e, points).max() <= 1.0 + CONTAIN


def test_batch_equals_single_fits_and_permutation_invariance():
    rng = np.random.default_rng(4)
    labels = hexguide.grid_dbscan(rng.random((60, 60)) < 0.25, k=1, min_pts=2)
    origin, res = (-3.0, 2.0), 0.1
    batch = hexguide.cluster_ellipses(labels, origin, res)
    for j in range(batch.shape[0]):
        corners = cell_corners(np.argwhere(labels == j), origin, res)
        single = hexguide.min_bounding_ellipse(rng.permutation(corners))
        assert area(batch[j]) == pytest.approx(area(single), rel=1e-7)
        np.testing.assert_allclose(batch[j, :2], single[:2], atol=1e-6 * res)


def test_clustering_scene_ellipses():
    from hexguide.sim import clustering_scene

    n = 300
    grid = clustering_scene(0).occupancy((-7.5, -7.5), 15 / n, (n, n))
    labels = hexguide.grid_dbscan(grid, k=1, min_pts=3)
    ellipses = hexguide.cluster_ellipses(labels, (-7.5, -7.5), 15 / n)
    assert ellipses.shape[0] == labels.max() + 1 > 10
    for j, e in enumerate(ellipses):
        assert_valid(tuple(e))
        corners = cell_corners(np.argwhere(labels == j), (-7.5, -7.5), 15 / n)
        assert levels(e, corners).max() <= 1.0 + CONTAIN


def test_labels_without_clusters_and_other_integer_dtypes():
    assert hexguide.cluster_ellipses(np.full((3, 3), -1), (0, 0), 1.0).shape == (0, 5)
    assert hexguide.cluster_ellipses(np.zeros((0, 4), dtype=np.int32), (0, 0), 1.0).shape == (0, 5)
    labels = np.array([[0, 0, -1], [-1, 1, 1]], dtype=np.int8)
    np.testing.assert_array_equal(
        hexguide.cluster_ellipses(labels, (0, 0), 1.0),
        hexguide.cluster_ellipses(labels.astype(np.int32), (0, 0), 1.0),
    )
    # Non-contiguous views are accepted.
    wide = np.repeat(labels.astype(np.int32), 2, axis=1)
    np.testing.assert_array_equal(
        hexguide.cluster_ellipses(wide[:, ::2], (0, 0), 1.0),
        hexguide.cluster_ellipses(labels.astype(np.int32), (0, 0), 1.0),
    )


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("points", "error", "match"),
    [
        (np.zeros((0, 2)), ValueError, "points"),
        (np.zeros((4, 3)), ValueError, "points must have shape"),
        (np.zeros(6), ValueError, "points must have shape"),
        ([[0.0, 0.0]], ValueError, "collinear"),
        ([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]], ValueError, "collinear"),
        ([[1.0, 2.0]] * 5, ValueError, "collinear"),
        ([[0.0, 0.0], [1.0, np.nan], [0.0, 1.0]], ValueError, "finite"),
        ([[0.0, 0.0], [np.inf, 0.0], [0.0, 1.0]], ValueError, "finite"),
        ([[-1e308, -1e308], [1e308, -1e308], [0.0, 1e308]], ValueError, "overflows"),
        ("abc", TypeError, "points"),
        (None, TypeError, "points"),
        (np.array([["a", "b"]]), TypeError, "points"),
    ],
)
def test_min_bounding_ellipse_bad_input(points, error, match):
    with pytest.raises(error, match=match):
        hexguide.min_bounding_ellipse(points)


@pytest.mark.parametrize(
    ("labels", "origin", "res", "error", "match"),
    [
        (np.zeros(5, dtype=np.int32), (0, 0), 1.0, ValueError, "labels.*2-D"),
        (np.zeros((2, 2, 2), dtype=np.int32), (0, 0), 1.0, ValueError, "labels.*2-D"),
        (np.zeros((3, 3)), (0, 0), 1.0, TypeError, "labels.*integer"),
        (np.array([[0, 2]], dtype=np.int32), (0, 0), 1.0, ValueError, "labels skip cluster"),
        (np.array([[2**31 - 1]], dtype=np.int32), (0, 0), 1.0, ValueError, "labels skip cluster"),
        (np.array([[0, -2]], dtype=np.int32), (0, 0), 1.0, ValueError, "labels"),
        (np.array([[0, -2]], dtype=np.int64), (0, 0), 1.0, ValueError, "labels"),
        (np.zeros((3, 3), dtype=np.int32), (0, 0), 0.0, ValueError, "resolution"),
        (np.zeros((3, 3), dtype=np.int32), (0, 0), -1.0, ValueError, "resolution"),
        (np.zeros((3, 3), dtype=np.int32), (0, 0), math.nan, ValueError, "resolution"),
        (np.zeros((3, 3), dtype=np.int32), (0, math.inf), 1.0, ValueError, "origin"),
        (np.zeros((3, 3), dtype=np.int32), (0, 0), 1e308, ValueError, "overflows"),
        (np.zeros((3, 3), dtype=np.int32), (0,), 1.0, ValueError, "origin"),
        (np.zeros((3, 3), dtype=np.int32), 5.0, 1.0, TypeError, "origin"),
        ("labels", (0, 0), 1.0, TypeError, "labels"),
    ],
)
def test_cluster_ellipses_bad_input(labels, origin, res, error, match):
    with pytest.raises(error, match=match):
        hexguide.cluster_ellipses(labels, origin, res)


# --- several ellipses per cluster (the perception stage's cover) ------------------------------


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    ratio=st.floats(1.7, 10.0),
    cap=st.integers(1, 40),
    footprint=st.floats(0.0, 0.5),
    whole=st.sampled_from([0.0, 0.5, 1.0, 1.5]),
)
# a short cluster whose ellipse enters the disc but no nearer than its cells: kept whole
@example(seed=37, ratio=2.0, cap=1, footprint=0.484375, whole=1.0)
def test_cover_contains_every_cell_keeps_the_ratio_the_cap_and_the_footprint(
    seed, ratio, cap, footprint, whole
):
    """Random clusters of line segments, L-shapes and blobs: every corner of every cell lies in
    an ellipse of its own cluster, every ellipse keeps the area ratio unless it is counted as
    left over for want of room, at most `cap` ellipses, none reaching into the footprint disc
    nearer the robot than its cluster's cells by more than a cell. A cluster whose ellipse is at
    most `min_split_length` long and clear of the disc is one ellipse, exempt from the area
    rule."""
    rng = np.random.default_rng(seed)
    res = 0.05
    n = 120
    occupied = np.zeros((n, n), dtype=bool)
    for _ in range(int(rng.integers(1, 6))):
        x0, y0 = rng.integers(5, n - 45, 2)
        kind = rng.integers(3)
        length = int(rng.integers(3, 40))
        if kind == 0:
            occupied[y0, x0 : x0 + length] = True
        elif kind == 1:
            occupied[y0, x0 : x0 + length] = True
            occupied[y0 : y0 + length, x0] = True
        else:
            occupied[y0 : y0 + length // 3 + 1, x0 : x0 + length // 2 + 1] = True
    robot = (n // 2 * res, n // 2 * res)
    # no cell within the footprint (the local map leaves them out)
    gy, gx = np.mgrid[0:n, 0:n]
    centre_d = np.hypot((gx + 0.5) * res - robot[0], (gy + 0.5) * res - robot[1])
    occupied &= centre_d >= footprint + res * math.sqrt(0.5)
    labels = grid_dbscan(occupied, 1, 1)
    cells = np.flatnonzero(occupied.ravel()).astype(np.int32)
    options = _core.CoverOptions()
    options.max_area_ratio = ratio
    options.max_ellipses = cap
    options.footprint_x, options.footprint_y = robot
    options.footprint_radius = footprint
    options.min_split_length = whole
    ellipses, cluster, count, info = _core.cover_clusters(labels, cells, 0.0, 0.0, res, options)
    assert ellipses.shape[0] <= cap
    n_clusters = int(labels.max()) + 1
    assert info["clusters"] == n_clusters
    d = ellipse_signed_distance(np.array([robot]), ellipses).reshape(-1)
    # the short clusters (their own ellipse, from every cell corner, at most `whole` long) that
    # stay clear of the footprint disc are one ellipse each, exempt from the area rule
    iy, ix = np.nonzero(labels >= 0)
    exempt = np.zeros(ellipses.shape[0], dtype=bool)
    for label in range(n_clusters):
        mine = labels[iy, ix] == label
        corners = np.concatenate(
            [
                np.stack([(ix[mine] + dx) * res, (iy[mine] + dy) * res], axis=1)
                for dx in (0, 1)
                for dy in (0, 1)
            ]
        )
        own = hexguide.min_bounding_ellipse(corners)
        length = 2.0 * max(own[2], own[3])
        if abs(length - whole) < 1e-6:
            continue  # on the threshold: either reading is right
        # the footprint rule splits it only where it comes nearer the robot than its own cells
        # by more than a cell
        gap_x = np.maximum.reduce(
            [ix[mine] * res - robot[0], 0 * ix[mine], robot[0] - (ix[mine] + 1) * res]
        )
        gap_y = np.maximum.reduce(
            [iy[mine] * res - robot[1], 0 * iy[mine], robot[1] - (iy[mine] + 1) * res]
        )
        to_own = ellipse_signed_distance(np.array(robot), own)
        reaches = footprint > 0.0 and to_own < min(footprint, np.hypot(gap_x, gap_y).min() - res)
        if length < whole and not reaches:
            # one ellipse (none if it was dropped for the cap)
            assert (cluster == label).sum() == 1 or info["dropped"] > 0
            assert (cluster == label).sum() <= 1
            exempt |= cluster == label
    area = math.pi * ellipses[:, 2] * ellipses[:, 3]
    over = (area > ratio * count * res * res * (1 + 1e-9)) & ~exempt
    if info["dropped"] == 0:
        assert int(over.sum()) == info["over_ratio"]
    if not info["cap_reached"]:
        assert not over.any()
    if footprint > 0 and ellipses.shape[0]:
        # none reaches into the disc nearer the robot than its own cells by more than a cell
        gap_x = np.maximum.reduce([ix * res - robot[0], 0 * ix, robot[0] - (ix + 1) * res])
        gap_y = np.maximum.reduce([iy * res - robot[1], 0 * iy, robot[1] - (iy + 1) * res])
        cell_d = np.hypot(gap_x, gap_y)
        own = labels[iy, ix]
        nearest = np.array([cell_d[own == label].min() for label in cluster])
        assert (d >= np.minimum(footprint, nearest - res) - 1e-9).all()
    if info["dropped"] == 0:
        for label in range(n_clusters):
            mine = ellipses[cluster == label]
            iy, ix = np.nonzero(labels == label)
            assert count[cluster == label].sum() == iy.size
            for dx in (0, 1):
                for dy in (0, 1):
                    px, py = (ix + dx) * res, (iy + dy) * res
                    assert np.any([_inside(e, px, py) for e in mine], axis=0).all()


def _inside(ellipse, x, y):
    cx, cy, a, b, th = ellipse
    c, s = math.cos(th), math.sin(th)
    u = (c * (x - cx) + s * (y - cy)) / a
    v = (c * (y - cy) - s * (x - cx)) / b
    return u * u + v * v <= 1.0 + 1e-9
