"""The global route: A* on a static occupancy map, shortcut smoothing, and the time-parameterised
reference `x^d_k` the GN terms of the FC-MPC track.

Grids are row-major `[iy, ix]`, cell centre `x = x0 + (ix + 0.5) res`, `y = y0 + (iy + 0.5) res`.
Obstacles are inflated by the larger of the robot's and the user's clearance: the user walks on
the route behind the robot (the cane trails along the heading), so the corridor must fit both.
A* moves to the 8 neighbours (cost `res`, diagonals `sqrt(2) res`) and never cuts a corner: a
diagonal step needs both orthogonal cells free. The octile heuristic is consistent, so the path is
a shortest one on that graph.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any, List, Optional, Tuple

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from .. import _validation as v

__all__ = ["Route", "RouteConfig", "astar", "inflate", "line_of_sight", "plan_route", "shortcut"]

_SQRT2 = math.sqrt(2.0)
_MOVES = (
    (-1, 0, 1.0),
    (1, 0, 1.0),
    (0, -1, 1.0),
    (0, 1, 1.0),
    (-1, -1, _SQRT2),
    (-1, 1, _SQRT2),
    (1, -1, _SQRT2),
    (1, 1, _SQRT2),
)


def _grid(occupancy: Any, name: str = "occupancy") -> NDArray[np.bool_]:
    if isinstance(occupancy, (str, bytes)) or occupancy is None:
        raise TypeError(f"{name} must be a 2-D boolean array")
    grid = np.asarray(occupancy)
    if grid.ndim != 2 or grid.shape[0] == 0 or grid.shape[1] == 0:
        raise ValueError(f"{name} must be a non-empty 2-D array [iy, ix], got shape {grid.shape}")
    if grid.dtype != np.bool_:
        if grid.dtype.kind not in "iuf":
            raise TypeError(f"{name} must be boolean, got dtype {grid.dtype}")
        grid = grid != 0
    return np.ascontiguousarray(grid)


def inflate(occupancy: Any, resolution: float, radius: float) -> NDArray[np.bool_]:
    """Occupied cells grown by `radius` (m): a cell is blocked when its centre is within
    `radius + res/2` of an occupied cell's centre (the half cell covers the occupied square)."""
    grid = _grid(occupancy)
    res = v.positive(resolution, "resolution")
    radius = v.non_negative(radius, "radius")
    if not grid.any():
        return grid.copy()
    distance = ndimage.distance_transform_edt(~grid) * res
    return distance <= radius + 0.5 * res


def astar(
    free: Any, start: Tuple[int, int], goal: Tuple[int, int]
) -> Tuple[Optional[NDArray[np.int64]], float]:
    """Shortest 8-connected path on `free[iy, ix]` from `start` to `goal` (cells `(iy, ix)`).

    Returns
    -------
    cells : (n, 2) int array of `(iy, ix)` from start to goal, or None when unreachable.
    cost : path length in cells (straight 1, diagonal sqrt(2)); inf when unreachable.
    """
    grid = _grid(free, "free")
    ny, nx = grid.shape
    for name, cell in (("start", start), ("goal", goal)):
        if len(cell) != 2 or not all(isinstance(c, (int, np.integer)) for c in cell):
            raise TypeError(f"{name} must be a pair of integer cell indices (iy, ix)")
        if not (0 <= cell[0] < ny and 0 <= cell[1] < nx):
            raise ValueError(f"{name} {tuple(cell)} is outside the grid {grid.shape}")
        if not grid[cell[0], cell[1]]:
            raise ValueError(f"{name} {tuple(cell)} is not a free cell")
    sy, sx = int(start[0]), int(start[1])
    gy, gx = int(goal[0]), int(goal[1])
    flat_free = grid.ravel()
    g_cost = np.full(ny * nx, np.inf)
    parent = np.full(ny * nx, -1, dtype=np.int64)
    closed = np.zeros(ny * nx, dtype=bool)
    start_i = sy * nx + sx
    goal_i = gy * nx + gx
    g_cost[start_i] = 0.0

    def heuristic(iy: int, ix: int) -> float:
        dy = abs(iy - gy)
        dx = abs(ix - gx)
        return (dx + dy) + (_SQRT2 - 2.0) * min(dx, dy)

    heap: List[Tuple[float, float, int]] = [(heuristic(sy, sx), 0.0, start_i)]
    while heap:
        _, g_here, index = heapq.heappop(heap)
        if closed[index]:
            continue
        closed[index] = True
        if index == goal_i:
            break
        iy, ix = divmod(index, nx)
        for dy, dx, step in _MOVES:
            jy = iy + dy
            jx = ix + dx
            if jy < 0 or jy >= ny or jx < 0 or jx >= nx:
                continue
            j = jy * nx + jx
            if closed[j] or not flat_free[j]:
                continue
            if dy and dx and not (flat_free[iy * nx + jx] and flat_free[jy * nx + ix]):
                continue
            candidate = g_here + step
            if candidate < g_cost[j]:
                g_cost[j] = candidate
                parent[j] = index
                heapq.heappush(heap, (candidate + heuristic(jy, jx), candidate, j))
    if not closed[goal_i]:
        return None, math.inf
    path = [goal_i]
    while path[-1] != start_i:
        path.append(int(parent[path[-1]]))
    path.reverse()
    cells = np.array([divmod(i, nx) for i in path], dtype=np.int64)
    return cells, float(g_cost[goal_i])


def line_of_sight(free: Any, a: Tuple[float, float], b: Tuple[float, float]) -> bool:
    """True when the segment between cell-coordinate points `a`, `b` (`(iy, ix)`, centres at
    integers) crosses free cells only; sampled every 1/8 cell, plus every cell the samples'
    corner-neighbours share on a diagonal crossing."""
    grid = _grid(free, "free")
    a_arr = np.asarray(a, dtype=float)
    b_arr = np.asarray(b, dtype=float)
    n = max(2, math.ceil(np.max(np.abs(b_arr - a_arr)) * 8.0) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    points = a_arr + t * (b_arr - a_arr)
    cells = np.floor(points + 0.5).astype(np.int64)
    ny, nx = grid.shape
    if np.any(cells < 0) or np.any(cells[:, 0] >= ny) or np.any(cells[:, 1] >= nx):
        return False
    if not np.all(grid[cells[:, 0], cells[:, 1]]):
        return False
    # a diagonal jump between consecutive samples passes through a corner: both sides must be free
    jumps = np.nonzero(np.all(cells[1:] != cells[:-1], axis=1))[0]
    for i in jumps:
        c0, c1 = cells[i], cells[i + 1]
        if not (grid[c0[0], c1[1]] and grid[c1[0], c0[1]]):
            return False
    return True


def shortcut(cells: Any, free: Any) -> NDArray[np.int64]:
    """Greedy shortcutting: from each kept cell jump to the farthest later cell in line of sight.
    Returns the kept cells (k, 2), first and last included."""
    path = np.asarray(cells, dtype=np.int64)
    if path.ndim != 2 or path.shape[1] != 2 or path.shape[0] == 0:
        raise ValueError(f"cells must have shape (n, 2), got {path.shape}")
    grid = _grid(free, "free")
    kept = [0]
    i = 0
    last = path.shape[0] - 1
    while i < last:
        j = last
        while j > i + 1 and not line_of_sight(grid, tuple(path[i]), tuple(path[j])):
            j -= 1
        kept.append(j)
        i = j
    return path[kept]


class Route:
    """A polyline route with arc-length parameterisation.

    Parameters
    ----------
    waypoints : (n, 2) world points, n >= 1; consecutive duplicates are dropped.
    """

    def __init__(self, waypoints: Any) -> None:
        pts = v.real_array(waypoints, "waypoints", shape=(None, 2), allow_nonfinite=False)
        if pts.shape[0] == 0:
            raise ValueError("waypoints must hold at least one point")
        keep = np.ones(pts.shape[0], dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-12
        self.waypoints = pts[keep]
        seg = np.diff(self.waypoints, axis=0)
        self._seg = seg
        self._seg_len = np.linalg.norm(seg, axis=1)
        self._s = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self._heading = np.arctan2(seg[:, 1], seg[:, 0]) if seg.shape[0] else np.zeros(1)

    @property
    def length(self) -> float:
        return float(self._s[-1])

    def closest(self, position: Any, s_hint: Optional[float] = None, window: float = 2.0) -> float:
        """Arc length of the route point closest to `position` (2,); with `s_hint`, only the
        part within `[s_hint - window/4, s_hint + window]` is searched (no jumps across loops)."""
        p = v.real_array(position, "position", shape=(2,), allow_nonfinite=False)
        if self._seg.shape[0] == 0:
            return 0.0
        t = np.einsum("ij,ij->i", p[None] - self.waypoints[:-1], self._seg) / self._seg_len**2
        t = np.clip(t, 0.0, 1.0)
        s = self._s[:-1] + t * self._seg_len
        foot = self.waypoints[:-1] + t[:, None] * self._seg
        dist = np.linalg.norm(foot - p[None], axis=1)
        if s_hint is not None:
            hint = v.finite(s_hint, "s_hint")
            window = v.positive(window, "window")
            outside = (self._s[1:] < hint - 0.25 * window) | (self._s[:-1] > hint + window)
            if not np.all(outside):
                dist = np.where(outside, np.inf, dist)
        return float(s[int(np.argmin(dist))])

    def point(self, s: Any) -> NDArray[np.float64]:
        """Poses `(x, y, heading)` at arc lengths `s` (clamped to the route), shape (..., 3)."""
        s_arr = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        if self._seg.shape[0] == 0:
            out = np.zeros((*s_arr.shape, 3))
            out[..., :2] = self.waypoints[0]
            return out
        i = np.clip(np.searchsorted(self._s, s_arr, side="right") - 1, 0, self._seg.shape[0] - 1)
        frac = (s_arr - self._s[i]) / self._seg_len[i]
        xy = self.waypoints[i] + frac[..., None] * self._seg[i]
        return np.concatenate([xy, self._heading[i][..., None]], axis=-1)

    def reference(
        self,
        position: Any,
        horizon: int,
        dt: float,
        speed: float,
        s_hint: Optional[float] = None,
    ) -> Tuple[NDArray[np.float64], float]:
        """The reference `x^d_k`, k = 0..Z, shape (Z+1, 3): from the route point closest to
        `position`, advancing `speed * dt` per step and holding the end of the route.
        Returns it and the arc length it starts from."""
        z = v.integer_at_least(horizon, "horizon", 1)
        dt = v.positive(dt, "dt")
        speed = v.non_negative(speed, "speed")
        s0 = self.closest(position, s_hint)
        s = np.minimum(s0 + speed * dt * np.arange(z + 1), self.length)
        ref = self.point(s)
        ref[:, 2] = np.unwrap(ref[:, 2])
        return ref, s0


@dataclass(frozen=True)
class RouteConfig:
    """Clearances (m) the route keeps from mapped obstacles, and the nominal speed (m/s)."""

    robot_clearance: float = 0.45
    user_clearance: float = 0.45
    speed: float = 0.4

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "robot_clearance", v.non_negative(self.robot_clearance, "robot_clearance")
        )
        object.__setattr__(
            self, "user_clearance", v.non_negative(self.user_clearance, "user_clearance")
        )
        object.__setattr__(self, "speed", v.positive(self.speed, "speed"))


def plan_route(
    occupancy: Any,
    origin: Any,
    resolution: float,
    start: Any,
    goal: Any,
    config: Optional[RouteConfig] = None,
) -> Route:
    """A* between world points on the inflated map, shortcut-smoothed, as a Route.

    Parameters
    ----------
    occupancy : (ny, nx) bool map, row-major `[iy, ix]`.
    origin : (2,) world `(x0, y0)` of the grid corner.
    resolution : cell size (m).
    start, goal : (2,) world points; the route starts and ends exactly there.
    config : RouteConfig (clearances), defaults if None.

    Raises ValueError when start or goal is blocked after inflation or no route exists.
    """
    cfg = config or RouteConfig()
    grid = _grid(occupancy)
    x0 = v.real_array(origin, "origin", shape=(2,), allow_nonfinite=False)
    res = v.positive(resolution, "resolution")
    p0 = v.real_array(start, "start", shape=(2,), allow_nonfinite=False)
    p1 = v.real_array(goal, "goal", shape=(2,), allow_nonfinite=False)
    blocked = inflate(grid, res, max(cfg.robot_clearance, cfg.user_clearance))
    free = ~blocked

    def cell(p: NDArray[np.float64], name: str) -> Tuple[int, int]:
        ix = math.floor((p[0] - x0[0]) / res)
        iy = math.floor((p[1] - x0[1]) / res)
        if not (0 <= iy < grid.shape[0] and 0 <= ix < grid.shape[1]):
            raise ValueError(f"{name} {tuple(p)} is outside the map")
        if not free[iy, ix]:
            raise ValueError(f"{name} {tuple(p)} is within the clearance of an obstacle")
        return iy, ix

    cells, _ = astar(free, cell(p0, "start"), cell(p1, "goal"))
    if cells is None:
        raise ValueError("no route between start and goal on the inflated map")
    kept = shortcut(cells, free)
    world = np.stack([x0[0] + (kept[:, 1] + 0.5) * res, x0[1] + (kept[:, 0] + 0.5) * res], axis=1)
    world[0] = p0
    world[-1] = p1
    return Route(world)
