"""The global route: A* on a static occupancy map, shortcut smoothing, and the time-parameterised
reference `x^d_k` the GN terms of the FC-MPC track.

Grids are row-major `[iy, ix]`, cell centre `x = x0 + (ix + 0.5) res`, `y = y0 + (iy + 0.5) res`.
Obstacles are inflated by the larger of the robot's and the user's clearance: the user walks on
the route behind the robot (the cane trails along the heading), so the corridor must fit both.
A* moves to the 8 neighbours (cost `res`, diagonals `sqrt(2) res`) and never cuts a corner: a
diagonal step needs both orthogonal cells free. The octile heuristic is consistent, so the path is
a shortest one on that graph. The search runs in C++ (`cpp/src/route_astar.cpp`) without the GIL:
reachability is settled first by labelling the free regions, so an unreachable goal costs one
pass over the grid, then jump point search (A* over the cells where a shortest path may turn)
finds the path; `method="astar"` expands every cell instead, with the same costs.

World coordinates are refused beyond `MAX_COORDINATE` metres: that is larger than any map frame
on Earth (UTM northings stay below 1e7 m), and beyond it arc lengths and squared segment
lengths lose the precision, and eventually the range, the reference needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Tuple

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from .. import _core
from .. import _validation as v
from .._validation import MAX_COORDINATE

__all__ = [
    "MAX_COORDINATE",
    "MAX_GRID_CELLS",
    "Route",
    "RouteConfig",
    "astar",
    "inflate",
    "line_of_sight",
    "plan_route",
    "shortcut",
]

#: The largest |x| or |y| (m) a route, a map origin or a query point may have.
#: The largest grid `astar` searches: it keeps 13 bytes per cell.
MAX_GRID_CELLS = 1 << 28


def _coordinates(value: Any, name: str, shape: Tuple[Optional[int], ...]) -> NDArray[np.float64]:
    """Finite world coordinates within +-MAX_COORDINATE, as float64."""
    points = v.real_array(value, name, shape=shape, allow_nonfinite=False)
    if points.size and float(np.max(np.abs(points))) > MAX_COORDINATE:
        raise ValueError(
            f"{name} must lie within +-{MAX_COORDINATE:g} m of the map frame's origin, got "
            f"{float(np.max(np.abs(points))):g}"
        )
    return points


def _grid(occupancy: Any, name: str = "occupancy") -> NDArray[np.bool_]:
    if isinstance(occupancy, (str, bytes)) or occupancy is None:
        raise TypeError(f"{name} must be a 2-D boolean array")
    grid = v.as_numeric_array(occupancy, name)
    if grid.ndim != 2 or grid.shape[0] == 0 or grid.shape[1] == 0:
        raise ValueError(f"{name} must be a non-empty 2-D array [iy, ix], got shape {grid.shape}")
    if grid.dtype != np.bool_:
        if grid.dtype.kind not in "iuf":
            raise TypeError(f"{name} must be boolean, got dtype {grid.dtype}")
        grid = grid != 0
    return np.ascontiguousarray(grid)


def _searchable(grid: NDArray[np.bool_], name: str) -> NDArray[np.bool_]:
    if grid.size > MAX_GRID_CELLS:
        raise ValueError(
            f"{name} must have at most {MAX_GRID_CELLS} cells (the search keeps 13 bytes per "
            f"cell), got shape {grid.shape}"
        )
    return grid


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
    free: Any, start: Tuple[int, int], goal: Tuple[int, int], method: str = "jps"
) -> Tuple[Optional[NDArray[np.int64]], float]:
    """Shortest 8-connected path on `free[iy, ix]` from `start` to `goal` (cells `(iy, ix)`).

    `method` is "jps" (jump point search) or "astar" (plain A*); both give a shortest path,
    not necessarily the same one.

    Returns
    -------
    cells : (n, 2) int array of `(iy, ix)` from start to goal, or None when unreachable.
    cost : path length in cells (straight 1, diagonal sqrt(2)); inf when unreachable.
    """
    if method not in ("jps", "astar"):
        raise ValueError(f"method must be 'jps' or 'astar', got {method!r}")
    grid = _searchable(_grid(free, "free"), "free")
    ny, nx = grid.shape
    cells = []
    for name, cell in (("start", start), ("goal", goal)):
        if isinstance(cell, (str, bytes)) or not hasattr(cell, "__len__"):
            raise TypeError(f"{name} must be a pair of integer cell indices (iy, ix)")
        if len(cell) != 2 or not all(
            isinstance(c, (int, np.integer)) and not isinstance(c, bool) for c in cell
        ):
            raise TypeError(f"{name} must be a pair of integer cell indices (iy, ix)")
        iy, ix = int(cell[0]), int(cell[1])
        if not (0 <= iy < ny and 0 <= ix < nx):
            raise ValueError(f"{name} {(iy, ix)} is outside the grid {grid.shape}")
        if not grid[iy, ix]:
            raise ValueError(f"{name} {(iy, ix)} is not a free cell")
        cells.append((iy, ix))
    path, cost, _ = _core.route_astar(grid, cells[0], cells[1], method)
    return path, float(cost)


def line_of_sight(free: Any, a: Tuple[float, float], b: Tuple[float, float]) -> bool:
    """True when the segment between cell-coordinate points `a`, `b` (`(iy, ix)`, centres at
    integers) crosses free cells only; sampled every 1/8 cell, plus every cell the samples'
    corner-neighbours share on a diagonal crossing."""
    grid = _grid(free, "free")
    a_arr = v.real_array(a, "a", shape=(2,), allow_nonfinite=False)
    b_arr = v.real_array(b, "b", shape=(2,), allow_nonfinite=False)
    ny, nx = grid.shape
    upper = np.array([ny - 0.5, nx - 0.5])
    if np.any(np.minimum(a_arr, b_arr) < -0.5) or np.any(np.maximum(a_arr, b_arr) >= upper):
        return False  # an end off the grid (checked first: it also bounds the sample count)
    n = max(2, math.ceil(np.max(np.abs(b_arr - a_arr)) * 8.0) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    points = a_arr + t * (b_arr - a_arr)
    cells = np.floor(points + 0.5).astype(np.int64)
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
    path = v.as_numeric_array(cells, "cells")
    if path.dtype.kind not in "iu":
        raise TypeError(f"cells must hold integer cell indices, got dtype {path.dtype}")
    path = path.astype(np.int64)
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
        pts = _coordinates(waypoints, "waypoints", (None, 2))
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
        p = _coordinates(position, "position", (2,))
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
        """Poses `(x, y, heading)` at arc lengths `s` (clamped to the route, so +-inf are its
        ends), shape (..., 3). NaN is refused."""
        s_arr = v.real_array(s, "s")
        if np.isnan(s_arr).any():
            raise ValueError("s must not be NaN")
        s_arr = np.clip(s_arr, 0.0, self.length)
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
    cfg = RouteConfig() if config is None else config
    grid = _searchable(_grid(occupancy), "occupancy")
    if not isinstance(cfg, RouteConfig):
        raise TypeError(f"config must be a RouteConfig or None, got {type(cfg).__name__}")
    x0 = _coordinates(origin, "origin", (2,))
    res = v.positive(resolution, "resolution")
    p0 = _coordinates(start, "start", (2,))
    p1 = _coordinates(goal, "goal", (2,))
    blocked = inflate(grid, res, max(cfg.robot_clearance, cfg.user_clearance))
    free = ~blocked

    def cell(p: NDArray[np.float64], name: str) -> Tuple[int, int]:
        # in float64 first: a tiny resolution can take the cell index beyond any int's range
        with np.errstate(over="ignore"):
            index = np.floor((p - x0) / res)
        if not (
            np.isfinite(index).all()
            and 0 <= index[1] < grid.shape[0]
            and 0 <= index[0] < grid.shape[1]
        ):
            raise ValueError(f"{name} {tuple(p)} is outside the map")
        ix, iy = int(index[0]), int(index[1])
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
