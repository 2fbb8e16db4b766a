"""Simulated worlds: rasterised footprints against an independent point-in-polygon test."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.path import Path

from hexguide.sim import Box, Cylinder, Pedestrian, World, clustering_scene


def box_polygon(box: Box) -> Path:
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    half_l, half_w = 0.5 * box.size[0], 0.5 * box.size[1]
    corners = [(-half_l, -half_w), (half_l, -half_w), (half_l, half_w), (-half_l, half_w)]
    return Path(
        [(box.center[0] + c * u - s * v, box.center[1] + s * u + c * v) for u, v in corners]
    )


def reference_occupancy(shapes, origin, res, shape, min_height=0.0):
    ny, nx = shape
    iy, ix = np.mgrid[:ny, :nx]
    centres = np.c_[(origin[0] + (ix + 0.5) * res).ravel(), (origin[1] + (iy + 0.5) * res).ravel()]
    grid = np.zeros(ny * nx, dtype=bool)
    for item in shapes:
        if item.height <= min_height:
            continue
        if isinstance(item, Box):
            grid |= box_polygon(item).contains_points(centres)
        else:
            grid |= np.hypot(*(centres - item.center).T) <= item.radius
    return grid.reshape(shape)


shapes_strategy = st.lists(
    st.one_of(
        st.builds(
            Box,
            center=st.tuples(st.floats(-4, 4), st.floats(-4, 4)),
            size=st.tuples(st.floats(0.05, 3), st.floats(0.05, 3)),
            yaw=st.floats(-4, 4),
            height=st.floats(0.05, 2),
        ),
        st.builds(
            Cylinder,
            center=st.tuples(st.floats(-4, 4), st.floats(-4, 4)),
            radius=st.floats(0.02, 1.5),
            height=st.floats(0.05, 2),
        ),
    ),
    max_size=6,
)


@settings(max_examples=60, deadline=None)
@given(
    shapes=shapes_strategy,
    origin=st.tuples(st.floats(-5, -3), st.floats(-5, -3)),
    res=st.floats(0.03, 0.3),
    ny=st.integers(1, 80),
    nx=st.integers(1, 80),
    min_height=st.floats(0.0, 1.0),
)
def test_occupancy_matches_point_in_polygon(shapes, origin, res, ny, nx, min_height):
    world = World(statics=tuple(shapes))
    grid = world.occupancy(origin, res, (ny, nx), min_height=min_height)
    expected = reference_occupancy(shapes, origin, res, (ny, nx), min_height)
    assert grid.dtype == np.bool_ and grid.shape == (ny, nx)
    # Cell centres lying on an edge to rounding may go either way.
    assert np.sum(grid != expected) <= 0.002 * grid.size + 2


def test_pedestrians_move_and_rows_are_y():
    walker = Pedestrian(start=(0.0, 0.0), velocity=(1.0, -0.5), radius=0.3, height=1.6)
    assert walker.at(2.0) == Cylinder((2.0, -1.0), 0.3, 1.6)
    world = World(statics=(Box((1.0, 3.0), (0.5, 0.5)),), pedestrians=(walker,))
    shapes = world.shapes_at(2.0)
    assert shapes[0] == world.statics[0] and shapes[1] == walker.at(2.0)
    grid = world.occupancy((-5.0, -5.0), 0.1, (100, 100), t=2.0)
    iy, ix = np.nonzero(grid)
    # Cell [iy, ix] has its centre at (x0 + (ix + .5) res, y0 + (iy + .5) res).
    ys = -5.0 + (iy + 0.5) * 0.1
    xs = -5.0 + (ix + 0.5) * 0.1
    assert np.all((np.hypot(xs - 2.0, ys + 1.0) <= 0.3) | ((np.abs(xs - 1) <= 0.25) & (ys > 2)))
    assert grid[int((3.0 + 5.0) / 0.1), int((1.0 + 5.0) / 0.1)]
    # The box is 1 m tall, the walker 1.6 m: a 1.2 m threshold keeps only the walker.
    tall = world.occupancy((-5.0, -5.0), 0.1, (100, 100), t=2.0, min_height=1.2)
    assert tall.sum() < grid.sum() and not tall[80, 60]


def test_clustering_scene_is_deterministic_and_clear_around_the_robot():
    a, b, c = clustering_scene(0), clustering_scene(0), clustering_scene(1)
    assert a == b and a != c
    grid = a.occupancy((-7.5, -7.5), 0.05, (300, 300))
    iy, ix = np.nonzero(grid)
    distance = np.hypot(-7.5 + (ix + 0.5) * 0.05, -7.5 + (iy + 0.5) * 0.05)
    assert distance.min() > 1.0
    assert 0.02 < grid.mean() < 0.2
    assert len(a.pedestrians) == 4 and len(a.statics) > 20


@pytest.mark.parametrize(
    ("make", "error", "match"),
    [
        (lambda: Box((0, 0), (0.0, 1.0)), ValueError, r"size\[0\]"),
        (lambda: Box((0, 0), (1.0, 1.0), height=-1.0), ValueError, "height"),
        (lambda: Box((0, math.nan), (1.0, 1.0)), ValueError, r"center\[1\]"),
        (lambda: Box((0, 0, 0), (1.0, 1.0)), ValueError, "center"),
        (lambda: Cylinder((0, 0), 0.0, 1.0), ValueError, "radius"),
        (lambda: Pedestrian((0, 0), "ab"), TypeError, "velocity must be a sequence"),
        (lambda: World(statics=(Box((0, 0), (1, 1)), "wall")), TypeError, r"statics\[1\]"),
        (lambda: World(pedestrians=(Cylinder((0, 0), 1, 1),)), TypeError, "pedestrians"),
        (lambda: World().occupancy((0, 0), 0.0, (3, 3)), ValueError, "resolution"),
        (lambda: World().occupancy((0, 0), 0.1, (0, 3)), ValueError, r"shape\[0\]"),
        (lambda: World().occupancy((0, 0), 0.1, 5), ValueError, "shape"),
        (lambda: World().occupancy((0, 0), 0.1, (3, 3), min_height=-1), ValueError, "min_height"),
        (lambda: World().shapes_at(math.inf), ValueError, "t"),
    ],
)
def test_bad_input(make, error, match):
    with pytest.raises(error, match=match):
        make()
