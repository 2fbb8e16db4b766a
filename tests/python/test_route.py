"""A* against networkx shortest paths, inflation, shortcutting and the route reference."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexguide.planning.route import (
    Route,
    RouteConfig,
    astar,
    inflate,
    line_of_sight,
    plan_route,
    shortcut,
)


def _networkx_length(free: np.ndarray, start, goal) -> float:
    """Independent reference: the same 8-connected no-corner-cutting graph, Dijkstra."""
    graph = nx.Graph()
    ny, nx_ = free.shape
    for iy in range(ny):
        for ix in range(nx_):
            if not free[iy, ix]:
                continue
            graph.add_node((iy, ix))
            for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
                jy, jx = iy + dy, ix + dx
                if not (0 <= jy < ny and 0 <= jx < nx_) or not free[jy, jx]:
                    continue
                if dy and dx and not (free[iy, jx] and free[jy, ix]):
                    continue
                graph.add_edge((iy, ix), (jy, jx), weight=math.hypot(dy, dx))
    try:
        return nx.dijkstra_path_length(graph, tuple(start), tuple(goal))
    except nx.NetworkXNoPath:
        return math.inf


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 0.35))
def test_astar_cost_equals_networkx(seed, density):
    rng = np.random.default_rng(seed)
    free = rng.random((18, 23)) >= density
    cells = np.argwhere(free)
    if len(cells) < 2:
        return
    start, goal = (
        tuple(int(c) for c in cells[i]) for i in rng.choice(len(cells), 2, replace=False)
    )
    path, cost = astar(free, start, goal)
    reference = _networkx_length(free, start, goal)
    if math.isinf(reference):
        assert path is None and math.isinf(cost)
        return
    assert cost == pytest.approx(reference, rel=1e-12)
    # the path itself is valid and has that length
    assert tuple(path[0]) == start and tuple(path[-1]) == goal
    steps = np.diff(path, axis=0)
    assert np.all(np.abs(steps) <= 1) and np.all(free[path[:, 0], path[:, 1]])
    assert np.sum(np.hypot(steps[:, 0], steps[:, 1])) == pytest.approx(cost)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, 10_000),
    st.floats(0.0, 0.5),
    st.integers(1, 40),
    st.integers(1, 40),
    st.booleans(),
)
def test_jump_point_search_and_plain_astar_equal_scipy_dijkstra(seed, density, ny, nx, boxes):
    """Both searches against scipy's Dijkstra on grids of random size, random clutter or
    random rectangles (walls and rooms, where jump point search prunes the most)."""
    from hexguide.bench.route import _scipy_peer

    rng = np.random.default_rng(seed)
    if boxes:
        free = np.ones((ny, nx), dtype=bool)
        for _ in range(int(rng.integers(0, 8))):
            y, x = rng.integers(0, ny), rng.integers(0, nx)
            h, w = rng.integers(1, 10, 2)
            free[y : y + h, x : x + w] = False
    else:
        free = rng.random((ny, nx)) >= density
    cells = np.argwhere(free)
    if len(cells) == 0:
        return
    start, goal = (tuple(int(c) for c in cells[i]) for i in rng.choice(len(cells), 2))
    reference, _ = _scipy_peer(free, start, goal)
    for method in ("jps", "astar"):
        path, cost = astar(free, start, goal, method=method)
        if math.isinf(reference):
            assert path is None and math.isinf(cost)
            continue
        assert cost == pytest.approx(reference, rel=1e-12, abs=1e-12)
        steps = np.diff(path, axis=0)
        assert np.all(np.abs(steps) <= 1) and np.all(free[path[:, 0], path[:, 1]])
        diagonal = np.all(steps != 0, axis=1)
        corner_a = free[path[:-1, 0][diagonal], path[1:, 1][diagonal]]
        corner_b = free[path[1:, 0][diagonal], path[:-1, 1][diagonal]]
        assert np.all(corner_a) and np.all(corner_b)  # no corner cut
        assert np.sum(np.hypot(steps[:, 0], steps[:, 1])) == pytest.approx(cost)


def test_inflation_radius():
    grid = np.zeros((21, 21), dtype=bool)
    grid[10, 10] = True
    blocked = inflate(grid, 0.1, 0.3)
    iy, ix = np.nonzero(blocked)
    dist = np.hypot(iy - 10, ix - 10) * 0.1
    assert dist.max() <= 0.35 + 1e-12
    # every cell within the radius is blocked
    yy, xx = np.mgrid[0:21, 0:21]
    assert np.all(blocked[np.hypot(yy - 10, xx - 10) * 0.1 <= 0.35])


def test_shortcut_keeps_line_of_sight_and_shortens():
    free = np.ones((30, 30), dtype=bool)
    free[5:25, 14:16] = False  # a wall to go around
    path, cost = astar(free, (15, 2), (15, 27))
    kept = shortcut(path, free)
    assert tuple(kept[0]) == (15, 2) and tuple(kept[-1]) == (15, 27)
    for a, b in zip(kept[:-1], kept[1:]):
        assert line_of_sight(free, tuple(a), tuple(b))
    length = np.sum(np.linalg.norm(np.diff(kept, axis=0), axis=1))
    assert length <= cost + 1e-9
    assert len(kept) < len(path)


def test_line_of_sight_blocks_through_walls_and_corners():
    free = np.ones((5, 5), dtype=bool)
    free[2, :] = False
    assert not line_of_sight(free, (0, 0), (4, 4))
    free = np.ones((2, 2), dtype=bool)
    free[0, 1] = False
    assert not line_of_sight(free, (0, 0), (1, 1))  # diagonal squeezing past a blocked corner


def test_plan_route_around_an_obstacle_with_clearance():
    res = 0.05
    grid = np.zeros((80, 120), dtype=bool)
    grid[20:60, 55:65] = True  # a box in the middle of a 6 m x 4 m room
    cfg = RouteConfig(robot_clearance=0.4, user_clearance=0.5)
    route = plan_route(grid, (0.0, 0.0), res, (0.5, 2.0), (5.5, 2.0), cfg)
    np.testing.assert_allclose(route.waypoints[0], [0.5, 2.0])
    np.testing.assert_allclose(route.waypoints[-1], [5.5, 2.0])
    occ = np.argwhere(grid)
    centres = np.stack([(occ[:, 1] + 0.5) * res, (occ[:, 0] + 0.5) * res], axis=1)
    samples = route.point(np.linspace(0, route.length, 400))[:, :2]
    clearance = np.min(np.linalg.norm(samples[:, None] - centres[None], axis=2))
    assert clearance >= 0.5 - res  # the wider clearance, up to the cell discretisation
    with pytest.raises(ValueError, match="start"):
        plan_route(grid, (0.0, 0.0), res, (3.0, 2.0), (5.5, 2.0), cfg)
    walled = grid.copy()
    walled[:, 55:65] = True
    with pytest.raises(ValueError, match="no route"):
        plan_route(walled, (0.0, 0.0), res, (0.5, 2.0), (5.5, 2.0), cfg)


def test_reference_advances_at_speed_and_stops_at_the_end():
    route = Route([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    assert route.length == pytest.approx(4.0)
    ref, s0 = route.reference([0.5, 0.3], horizon=10, dt=0.1, speed=0.5)
    assert s0 == pytest.approx(0.5)
    np.testing.assert_allclose(ref[:, 0], 0.5 + 0.05 * np.arange(11))
    np.testing.assert_allclose(ref[:, 1:], 0.0, atol=1e-12)
    ref, s0 = route.reference([2.1, 1.9], horizon=10, dt=0.1, speed=0.5)
    np.testing.assert_allclose(ref[-1], [2.0, 2.0, math.pi / 2])
    assert np.all(np.diff(ref[:, 1]) >= 0)
    assert ref[-1, 1] == ref[-2, 1]  # held at the end
    # a hint keeps the progress from jumping to a later part that passes closer
    loop = Route([[0, 0], [4, 0], [4, 1], [0, 1]])
    assert loop.closest([1.0, 0.6]) == pytest.approx(4 + 1 + 3)
    assert loop.closest([1.0, 0.6], s_hint=1.0) == pytest.approx(1.0)


def test_bad_input():
    with pytest.raises(ValueError, match="waypoints"):
        Route(np.zeros((0, 2)))
    with pytest.raises(ValueError, match="waypoints"):
        Route([[0, 0], [np.nan, 1]])
    with pytest.raises(ValueError, match="start"):
        astar(np.ones((3, 3), bool), (5, 0), (1, 1))
    with pytest.raises(TypeError, match="occupancy"):
        inflate("map", 0.1, 0.2)
