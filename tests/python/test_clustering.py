"""Grid DBSCAN against scikit-learn's DBSCAN with the Chebyshev metric on cell indices."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from sklearn.cluster import DBSCAN

import hexguide

K_VALUES = (1, 2, 3)
MIN_PTS_VALUES = (1, 3, 5, 9)


def sklearn_reference(grid: NDArray[np.bool_], k: int, min_pts: int):
    """Labels and core mask from sklearn DBSCAN(metric="chebyshev", eps=k) on cell indices."""
    labels = np.full(grid.shape, -1, dtype=np.int64)
    core = np.zeros(grid.shape, dtype=bool)
    cells = np.argwhere(grid)
    if len(cells):
        fit = DBSCAN(eps=k, min_samples=min_pts, metric="chebyshev").fit(cells)
        labels[tuple(cells.T)] = fit.labels_
        core[tuple(cells[fit.core_sample_indices_].T)] = True
    return labels, core


def assert_matches_sklearn(grid: NDArray[np.bool_], k: int, min_pts: int) -> None:
    labels, core = hexguide.grid_dbscan(grid, k=k, min_pts=min_pts, return_core=True)
    ref_labels, ref_core = sklearn_reference(grid, k, min_pts)
    assert labels.dtype == np.int32 and labels.shape == grid.shape
    assert core.dtype == np.bool_ and core.shape == grid.shape

    # Free cells are -1; core and noise sets are identical.
    assert np.all(labels[~grid] == -1)
    np.testing.assert_array_equal(core, ref_core)
    noise = grid & (labels == -1)
    np.testing.assert_array_equal(noise, grid & (ref_labels == -1))
    assert not np.any(core & (labels < 0))

    # Clusters are numbered 0..n-1 and partition the core cells exactly like sklearn's.
    n = int(labels.max()) + 1 if labels.size else 0
    assert n == (int(ref_labels.max()) + 1 if ref_labels.size else 0)
    assert set(np.unique(labels[grid & ~noise]).tolist()) == set(range(n))
    pairs = set(zip(labels[core].tolist(), ref_labels[core].tolist()))
    assert len(pairs) == len({a for a, _ in pairs}) == len({b for _, b in pairs}) == n

    # A border cell carries the label of a cluster with a core cell within reach.
    border = grid & ~core & (labels >= 0)
    for iy, ix in np.argwhere(border):
        window = (slice(max(0, iy - k), iy + k + 1), slice(max(0, ix - k), ix + k + 1))
        reachable = set(labels[window][core[window]].tolist())
        assert labels[iy, ix] in reachable


# --- grids -------------------------------------------------------------------------------------


def random_grid(rng: np.random.Generator, shape, density: float) -> NDArray[np.bool_]:
    return rng.random(shape) < density


def blobs(rng: np.random.Generator, shape) -> NDArray[np.bool_]:
    grid = np.zeros(shape, dtype=bool)
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    for _ in range(rng.integers(1, 6)):
        cy, cx = rng.uniform(0, shape[0]), rng.uniform(0, shape[1])
        r = rng.uniform(0.5, max(1.0, min(shape) / 3))
        grid |= (yy - cy) ** 2 + (xx - cx) ** 2 <= r * r
    return grid | (rng.random(shape) < 0.03)


def lines(rng: np.random.Generator, shape) -> NDArray[np.bool_]:
    grid = np.zeros(shape, dtype=bool)
    for _ in range(rng.integers(1, 5)):
        kind = rng.integers(0, 3)
        step = int(rng.integers(1, 4))  # dotted lines exercise the reach across gaps
        if kind == 0:
            grid[rng.integers(0, shape[0]), ::step] = True
        elif kind == 1:
            grid[::step, rng.integers(0, shape[1])] = True
        else:
            offset = int(rng.integers(-shape[0], shape[1]))
            for i in range(0, min(shape), step):
                if 0 <= i + offset < shape[1]:
                    grid[i, i + offset] = True
    return grid


def rings(rng: np.random.Generator, shape) -> NDArray[np.bool_]:
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    grid = np.zeros(shape, dtype=bool)
    for _ in range(rng.integers(1, 4)):
        cy, cx = rng.uniform(0, shape[0]), rng.uniform(0, shape[1])
        r = rng.uniform(1.0, max(1.5, min(shape) / 2))
        d = np.hypot(yy - cy, xx - cx)
        grid |= np.abs(d - r) <= rng.uniform(0.4, 1.5)
    return grid


def checkerboard(rng: np.random.Generator, shape) -> NDArray[np.bool_]:
    period = int(rng.integers(1, 4))
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return ((yy // period + xx // period) % 2).astype(bool)


STRUCTURED = {
    "blobs": blobs,
    "lines": lines,
    "rings": rings,
    "checkerboard": checkerboard,
    "empty": lambda rng, shape: np.zeros(shape, dtype=bool),
    "full": lambda rng, shape: np.ones(shape, dtype=bool),
}


@pytest.mark.parametrize("k", K_VALUES)
@pytest.mark.parametrize("min_pts", MIN_PTS_VALUES)
@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    rows=st.integers(1, 40),
    cols=st.integers(1, 40),
    density=st.floats(0.0, 1.0),
)
def test_random_grids_match_sklearn(k, min_pts, seed, rows, cols, density):
    grid = random_grid(np.random.default_rng(seed), (rows, cols), density)
    assert_matches_sklearn(grid, k, min_pts)


@pytest.mark.parametrize("k", K_VALUES)
@pytest.mark.parametrize("min_pts", MIN_PTS_VALUES)
@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kind=st.sampled_from(sorted(STRUCTURED)),
    seed=st.integers(0, 2**32 - 1),
    rows=st.integers(1, 48),
    cols=st.integers(1, 48),
)
def test_structured_grids_match_sklearn(k, min_pts, kind, seed, rows, cols):
    grid = STRUCTURED[kind](np.random.default_rng(seed), (rows, cols))
    assert_matches_sklearn(grid, k, min_pts)


@pytest.mark.parametrize(
    ("k", "min_pts", "shape", "density"),
    [
        (12, 20, (60, 70), 0.05),  # reach above the tap-sum limit: running window sums
        (200, 3, (150, 20), 0.02),  # window above 65535 cells: 32-bit counts, reach clamped
        (5, 200, (30, 30), 0.9),  # threshold above any count: no core cells
    ],
)
def test_wide_reach_and_thresholds_match_sklearn(k, min_pts, shape, density):
    grid = random_grid(np.random.default_rng(k + min_pts), shape, density)
    assert_matches_sklearn(grid, k, min_pts)


def test_clustering_scene_matches_sklearn():
    from hexguide.sim import clustering_scene

    grid = clustering_scene(1).occupancy((-7.5, -7.5), 0.1, (150, 150))
    grid |= np.random.default_rng(3).random(grid.shape) < 0.01
    assert_matches_sklearn(grid, 1, 3)
    assert_matches_sklearn(grid, 2, 5)


# --- semantics the perception loop relies on -------------------------------------------------


def test_eight_connectivity_for_k1():
    grid = np.zeros((6, 6), dtype=bool)
    grid[[0, 1, 2, 3], [0, 1, 2, 3]] = True  # a diagonal: 8-connected, one cluster
    grid[5, 5] = True  # Chebyshev distance 2 from (3, 3): separate
    labels = hexguide.grid_dbscan(grid, k=1, min_pts=1)
    assert set(labels[grid].tolist()) == {0, 1}
    assert np.all(labels[[0, 1, 2, 3], [0, 1, 2, 3]] == 0)
    assert labels[5, 5] == 1
    # With k = 2 the isolated cell is within reach.
    assert set(hexguide.grid_dbscan(grid, k=2, min_pts=1)[grid].tolist()) == {0}


def test_raster_numbering_and_scipy_label_for_k1_min_pts1():
    from scipy import ndimage

    grid = np.random.default_rng(5).random((80, 90)) < 0.3
    labels = hexguide.grid_dbscan(grid, k=1, min_pts=1)
    ref, n = ndimage.label(grid, structure=np.ones((3, 3), dtype=bool))
    # min_pts = 1 makes every occupied cell core: plain 8-connected components, numbered in
    # raster order of their first cell, as ndimage numbers them.
    np.testing.assert_array_equal(labels, ref.astype(np.int32) - 1)
    assert labels.max() + 1 == n


def test_uint8_any_nonzero_is_occupied_and_views_match_copies():
    rng = np.random.default_rng(11)
    grid = rng.random((50, 60)) < 0.4
    as_bytes = grid.astype(np.uint8) * rng.integers(1, 256, size=grid.shape).astype(np.uint8)
    expected = hexguide.grid_dbscan(grid, k=2, min_pts=4)
    np.testing.assert_array_equal(hexguide.grid_dbscan(as_bytes, k=2, min_pts=4), expected)
    for view in (grid[5:40, 7:50], grid[::2, ::3], grid.T, grid[::-1]):
        np.testing.assert_array_equal(
            hexguide.grid_dbscan(view, k=2, min_pts=4),
            hexguide.grid_dbscan(np.ascontiguousarray(view), k=2, min_pts=4),
        )
    assert hexguide.grid_dbscan([[True, False], [True, True]], min_pts=1).tolist() == [
        [0, -1],
        [0, 0],
    ]


def test_reused_clusterer_and_out_buffer():
    rng = np.random.default_rng(2)
    clusterer = hexguide.GridDbscan(k=1, min_pts=3)
    assert (clusterer.k, clusterer.min_pts) == (1, 3)
    # Big, small, big again: the kept workspace must not leak state between calls.
    for shape in ((120, 90), (7, 5), (1, 300), (300, 1), (120, 90)):
        grid = rng.random(shape) < 0.3
        out = np.empty(shape, dtype=np.int32)
        result = clusterer(grid, out)
        assert result is out or np.shares_memory(result, out)
        np.testing.assert_array_equal(out, hexguide.grid_dbscan(grid, k=1, min_pts=3))
        assert_matches_sklearn(grid, 1, 3)


def test_concurrent_calls_match_sequential_ones():
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(9)
    grids = [rng.random((int(rng.integers(50, 200)), 150)) < 0.3 for _ in range(16)]
    expected = [hexguide.grid_dbscan(g, k=2, min_pts=4) for g in grids]
    shared = hexguide.GridDbscan(k=2, min_pts=4)
    with ThreadPoolExecutor(max_workers=4) as pool:
        free = list(pool.map(lambda g: hexguide.grid_dbscan(g, k=2, min_pts=4), grids * 4))
        objects = list(pool.map(lambda g: shared(g), grids * 4))
    for got, want in zip(free + objects, expected * 8):
        np.testing.assert_array_equal(got, want)


def test_empty_grids():
    for shape in ((0, 0), (0, 7), (4, 0)):
        labels = hexguide.grid_dbscan(np.zeros(shape, dtype=bool))
        assert labels.shape == shape and labels.dtype == np.int32


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("occupancy", "kwargs", "error", "match"),
    [
        (np.zeros(5, dtype=bool), {}, ValueError, "occupancy.*2-D"),
        (np.zeros((2, 3, 4), dtype=bool), {}, ValueError, "occupancy.*2-D"),
        (np.zeros((4, 4)), {}, TypeError, "occupancy.*dtype"),
        (np.zeros((4, 4), dtype=np.int64), {}, TypeError, "occupancy.*dtype"),
        ("grid", {}, TypeError, "occupancy"),
        (None, {}, TypeError, "occupancy"),
        (np.zeros((4, 4), dtype=bool), {"k": 0}, ValueError, "k must be >= 1"),
        (np.zeros((4, 4), dtype=bool), {"k": -3}, ValueError, "k must be >= 1"),
        (np.zeros((4, 4), dtype=bool), {"min_pts": 0}, ValueError, "min_pts must be >= 1"),
        (np.zeros((4, 4), dtype=bool), {"k": 1.5}, TypeError, "k must be an integer"),
        (np.zeros((4, 4), dtype=bool), {"min_pts": True}, TypeError, "min_pts"),
    ],
)
def test_bad_input(occupancy, kwargs, error, match):
    with pytest.raises(error, match=match):
        hexguide.grid_dbscan(occupancy, **kwargs)


def test_bad_clusterer_arguments():
    with pytest.raises(ValueError, match="k must be >= 1"):
        hexguide.GridDbscan(k=0)
    with pytest.raises(ValueError, match="min_pts must be >= 1"):
        hexguide.GridDbscan(min_pts=0)
    clusterer = hexguide.GridDbscan()
    grid = np.zeros((4, 5), dtype=bool)
    with pytest.raises(TypeError, match="out"):
        clusterer(grid, np.empty((4, 5), dtype=np.int64))
    with pytest.raises(ValueError, match="out"):
        clusterer(grid, np.empty((5, 4), dtype=np.int32))
    with pytest.raises(ValueError, match="out"):
        clusterer(grid, np.empty((4, 10), dtype=np.int32)[:, ::2])


def test_huge_parameters_do_not_overflow():
    grid = np.random.default_rng(0).random((20, 20)) < 0.5
    labels = hexguide.grid_dbscan(grid, k=10**12, min_pts=1)
    assert set(labels[grid].tolist()) == {0}
    assert np.all(hexguide.grid_dbscan(grid, k=1, min_pts=10**12)[grid] == -1)


def test_bench_clustering_reports_every_method(capsys):
    import json

    from hexguide.bench.clustering import sensor_like_grid
    from hexguide.cli import main

    assert main(["bench", "clustering", "--sizes", "60", "--repeat", "3", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    (entry,) = report["grids"]
    assert set(entry["methods"]) == {"sklearn", "dbscan", "hexguide", "ndimage"}
    for method in entry["methods"].values():
        assert method["timing"]["median"] > 0 and method["clusters"] > 0
    assert set(entry["ratios"]) == {
        "sklearn_over_hexguide",
        "dbscan_over_hexguide",
        "hexguide_over_ndimage",
    }
    # The benchmarked grid is what grid DBSCAN and sklearn's Chebyshev DBSCAN agree on.
    grid, _, _ = sensor_like_grid(60, 0)
    assert entry["occupied"] == int(grid.sum())
    assert (
        entry["methods"]["hexguide"]["clusters"] == int(sklearn_reference(grid, 1, 3)[0].max()) + 1
    )


def test_bad_core_mask_is_refused_before_clustering():
    clusterer = hexguide.GridDbscan()
    grid = np.ones((4, 5), dtype=bool)
    labels = np.full((4, 5), 7, dtype=np.int32)
    for core, error in (
        (np.empty((4, 5), dtype=np.uint8), TypeError),
        ([[False] * 5] * 4, TypeError),
        (np.empty((5, 4), dtype=bool), ValueError),
        (np.empty((4, 10), dtype=bool)[:, ::2], ValueError),
    ):
        with pytest.raises(error, match="core"):
            clusterer(grid, labels, core)
        assert np.all(labels == 7)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_clusterer_reports_the_clusters_of_its_last_call(seed):
    rng = np.random.default_rng(seed)
    clusterer = hexguide.GridDbscan(k=1, min_pts=3)
    for density in (0.05, 0.3, 0.0):
        grid = rng.random((50, 70)) < density
        labels = clusterer(grid)
        assert clusterer.clusters == int(labels.max(initial=-1)) + 1


@pytest.mark.parametrize("k", [1, 2, 6, 9])
def test_stale_cells_reset_only_what_the_last_labelling_set(k):
    # The perception stage's loop: each frame resets the previous frame's occupied cells
    # (relabelled noise included) instead of the whole grid; the labels must be those of a
    # fresh grid, crowded rows and sparse ones alike.
    rng = np.random.default_rng(k)
    clusterer = hexguide.GridDbscan(k=k, min_pts=3)
    out = np.full((90, 120), -1, dtype=np.int32)
    previous = None
    for density in (0.02, 0.3, 0.0, 0.1, 0.6, 0.01):
        grid = rng.random(out.shape) < density
        grid[rng.integers(0, 90), :] = True  # one full row
        clusterer(grid, out, stale=previous)
        np.testing.assert_array_equal(out, hexguide.grid_dbscan(grid, k=k, min_pts=3))
        out.reshape(-1)[np.flatnonzero(grid)[::7]] = 1000  # what adopt_noise may set
        previous = np.flatnonzero(grid).astype(np.int32)
    with pytest.raises(ValueError, match="stale"):
        clusterer(grid, out, stale=np.array([out.size], dtype=np.int32))
    with pytest.raises(TypeError, match="stale"):
        clusterer(grid, out, stale=np.array([0], dtype=np.int64))
    with pytest.raises(ValueError, match="stale"):
        clusterer(grid, stale=np.array([0], dtype=np.int32))
