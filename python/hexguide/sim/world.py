"""Worlds of static shapes and moving pedestrians, in the world frame (SI, z up, ground z = 0).

Three primitives only, so that ray casting by the LiDAR simulator stays simple: an upright box
(walls, curbs, cardboard boxes, tables, clutter), an upright cylinder (pedestrians, poles, bins)
and an upright prism over a convex polygon (any simple polygon is a set of them).
A pedestrian is a cylinder moving at constant velocity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Union

import numpy as np
from numpy.typing import NDArray

from .._validation import finite, finite_tuple, grid_shape, integer_at_least, non_negative, positive
from .terrain import Terrain


def _pair(value: object, name: str, fields: tuple[str, str] = ("x", "y")) -> tuple[float, float]:
    x, y = finite_tuple(value, name, fields)
    return x, y


@dataclass(frozen=True)
class Box:
    """An upright box: footprint centre (x, y), size (length along yaw, width), top at height."""

    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0
    height: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _pair(self.center, "center"))
        size = _pair(self.size, "size", ("length", "width"))
        positive(size[0], "size[0]")
        positive(size[1], "size[1]")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "yaw", finite(self.yaw, "yaw"))
        object.__setattr__(self, "height", positive(self.height, "height"))

    def contains(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether the points (x, y) (broadcast together) lie in the footprint, edges included."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx = np.asarray(x, dtype=np.float64) - self.center[0]
        dy = np.asarray(y, dtype=np.float64) - self.center[1]
        u = c * dx + s * dy
        v = c * dy - s * dx
        return (np.abs(u) <= 0.5 * self.size[0]) & (np.abs(v) <= 0.5 * self.size[1])

    def distance(self, x: float, y: float) -> float:
        """Signed distance (m) from the point (x, y) to the footprint: > 0 outside, < 0 inside."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.center[0], y - self.center[1]
        u = abs(c * dx + s * dy) - 0.5 * self.size[0]
        v = abs(c * dy - s * dx) - 0.5 * self.size[1]
        if u <= 0.0 and v <= 0.0:
            return max(u, v)
        return math.hypot(max(u, 0.0), max(v, 0.0))

    def footprint_bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds (xmin, ymin, xmax, ymax) of the footprint."""
        c, s = abs(math.cos(self.yaw)), abs(math.sin(self.yaw))
        hx = 0.5 * (self.size[0] * c + self.size[1] * s)
        hy = 0.5 * (self.size[0] * s + self.size[1] * c)
        return (self.center[0] - hx, self.center[1] - hy, self.center[0] + hx, self.center[1] + hy)


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder: footprint centre (x, y), radius, top at z = height."""

    center: tuple[float, float]
    radius: float
    height: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _pair(self.center, "center"))
        object.__setattr__(self, "radius", positive(self.radius, "radius"))
        object.__setattr__(self, "height", positive(self.height, "height"))

    def contains(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether the points (x, y) (broadcast together) lie in the footprint, edge included."""
        dx = np.asarray(x, dtype=np.float64) - self.center[0]
        dy = np.asarray(y, dtype=np.float64) - self.center[1]
        return dx * dx + dy * dy <= self.radius * self.radius

    def distance(self, x: float, y: float) -> float:
        """Signed distance (m) from the point (x, y) to the footprint: > 0 outside, < 0 inside."""
        return math.hypot(x - self.center[0], y - self.center[1]) - self.radius

    def footprint_bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds (xmin, ymin, xmax, ymax) of the footprint."""
        r = self.radius
        return (self.center[0] - r, self.center[1] - r, self.center[0] + r, self.center[1] + r)


@dataclass(frozen=True)
class Prism:
    """An upright prism over a convex polygon (vertices counter-clockwise), top at height.
    Polygons that are not convex are made of several (`polygon_prisms`)."""

    vertices: tuple[tuple[float, float], ...]
    height: float

    def __post_init__(self) -> None:
        pts = tuple(_pair(v, f"vertices[{i}]") for i, v in enumerate(self.vertices))
        if len(pts) < 3:
            raise ValueError(f"vertices must hold at least 3 points, got {len(pts)}")
        a = np.array(pts)
        edges = np.roll(a, -1, axis=0) - a
        cross = (
            edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1]
            - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        )
        if np.any(cross <= 0.0):
            raise ValueError("vertices must form a convex polygon, counter-clockwise")
        object.__setattr__(self, "vertices", pts)
        object.__setattr__(self, "height", positive(self.height, "height"))

    def _edges(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        a = np.array(self.vertices)
        return a, np.roll(a, -1, axis=0) - a

    def contains(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether the points (x, y) (broadcast together) lie in the footprint, edges included."""
        a, e = self._edges()
        px = np.asarray(x, dtype=np.float64)[..., None]
        py = np.asarray(y, dtype=np.float64)[..., None]
        side = e[:, 0] * (py - a[:, 1]) - e[:, 1] * (px - a[:, 0])
        return np.all(side >= 0.0, axis=-1)

    def distance(self, x: float, y: float) -> float:
        """Signed distance (m) from the point (x, y) to the footprint: > 0 outside, < 0 inside."""
        a, e = self._edges()
        p = np.array([x, y])
        t = np.clip(((p - a) * e).sum(axis=1) / (e * e).sum(axis=1), 0.0, 1.0)
        nearest = a + t[:, None] * e
        d = float(np.min(np.hypot(*(nearest - p).T)))
        return -d if bool(self.contains(np.array(x), np.array(y))) else d

    @property
    def center(self) -> tuple[float, float]:
        a = np.array(self.vertices)
        return (float(a[:, 0].mean()), float(a[:, 1].mean()))

    def footprint_bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds (xmin, ymin, xmax, ymax) of the footprint."""
        a = np.array(self.vertices)
        return (
            float(a[:, 0].min()),
            float(a[:, 1].min()),
            float(a[:, 0].max()),
            float(a[:, 1].max()),
        )


def polygon_prisms(points: object, height: float) -> tuple[Prism, ...]:
    """A simple polygon (either orientation, not self-intersecting) extruded to `height`, as the
    triangles of its ear-clipping decomposition."""
    pts = [_pair(p, f"points[{i}]") for i, p in enumerate(points)]  # type: ignore[arg-type]
    if len(pts) < 3:
        raise ValueError("a polygon needs at least 3 points")
    area = 0.5 * sum(
        pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
        for i in range(len(pts))
    )
    if abs(area) < 1e-12:
        raise ValueError("the polygon has no area")
    if area < 0:
        pts = pts[::-1]
    remaining = list(range(len(pts)))
    triangles = []

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    guard = 0
    while len(remaining) > 3:
        guard += 1
        if guard > 10 * len(pts) ** 2:
            raise ValueError("the polygon intersects itself")
        for k in range(len(remaining)):
            i0, i1, i2 = remaining[k - 1], remaining[k], remaining[(k + 1) % len(remaining)]
            a, b, c = pts[i0], pts[i1], pts[i2]
            if cross(a, b, c) <= 1e-12:
                continue  # reflex or flat corner: not an ear
            inside = any(
                cross(a, b, pts[j]) >= 0 and cross(b, c, pts[j]) >= 0 and cross(c, a, pts[j]) >= 0
                for j in remaining
                if j not in (i0, i1, i2)
            )
            if not inside:
                triangles.append((a, b, c))
                del remaining[k]
                break
        else:
            raise ValueError("the polygon intersects itself")
    a, b, c = (pts[i] for i in remaining)
    if cross(a, b, c) > 1e-12:
        triangles.append((a, b, c))
    return tuple(Prism(tri, height) for tri in triangles)


Shape = Union[Box, Cylinder, Prism]


@dataclass(frozen=True)
class Pedestrian:
    """A walking person, modelled as a cylinder at `start + velocity * t`."""

    start: tuple[float, float]
    velocity: tuple[float, float]
    radius: float = 0.25
    height: float = 1.7

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _pair(self.start, "start"))
        object.__setattr__(self, "velocity", _pair(self.velocity, "velocity"))
        object.__setattr__(self, "radius", positive(self.radius, "radius"))
        object.__setattr__(self, "height", positive(self.height, "height"))

    def at(self, t: float) -> Cylinder:
        """The pedestrian's cylinder at time `t` (seconds)."""
        t = finite(t, "t")
        return Cylinder(
            center=(self.start[0] + self.velocity[0] * t, self.start[1] + self.velocity[1] * t),
            radius=self.radius,
            height=self.height,
        )


@dataclass(frozen=True)
class World:
    """Static shapes plus moving pedestrians, on flat ground (z = 0) or on a `terrain`
    (hexguide.sim.terrain.Terrain: slopes, ramps, curbs, drop-offs, rough ground)."""

    statics: tuple[Shape, ...] = ()
    pedestrians: tuple[Pedestrian, ...] = ()
    terrain: Optional[Terrain] = None

    def __post_init__(self) -> None:
        statics = tuple(self.statics)
        for i, shape in enumerate(statics):
            if not isinstance(shape, (Box, Cylinder, Prism)):
                raise TypeError(
                    f"statics[{i}] must be a Box, Cylinder or Prism, got {type(shape).__name__}"
                )
        pedestrians = tuple(self.pedestrians)
        for i, person in enumerate(pedestrians):
            if not isinstance(person, Pedestrian):
                raise TypeError(
                    f"pedestrians[{i}] must be a Pedestrian, got {type(person).__name__}"
                )
        object.__setattr__(self, "statics", statics)
        object.__setattr__(self, "pedestrians", pedestrians)
        if self.terrain is not None and not isinstance(self.terrain, Terrain):
            raise TypeError(f"terrain must be a Terrain or None, got {type(self.terrain).__name__}")

    def ground_height(self, x: float, y: float) -> float:
        """Height of the ground at (x, y): 0 without a terrain."""
        if self.terrain is None:
            return 0.0
        return float(self.terrain.height(np.array(x), np.array(y)))

    def shapes_at(self, t: float) -> list[Shape]:
        """The static shapes followed by the pedestrians' cylinders at time `t`."""
        t = finite(t, "t")
        return list(self.statics) + [p.at(t) for p in self.pedestrians]

    def occupancy(
        self,
        origin: tuple[float, float],
        resolution: float,
        shape: tuple[int, int],
        t: float = 0.0,
        min_height: float = 0.0,
    ) -> NDArray[np.bool_]:
        """Rasterise the footprints of the shapes taller than `min_height` at time `t`.

        Returns a bool grid of `shape` = (ny, nx), indexed [iy, ix], True where the cell centre
        (x0 + (ix + 0.5) * res, y0 + (iy + 0.5) * res) lies inside a footprint.
        """
        x0, y0 = _pair(origin, "origin", ("x0", "y0"))
        res = positive(resolution, "resolution")
        ny, nx = grid_shape(shape)
        min_height = non_negative(min_height, "min_height")
        grid = np.zeros((ny, nx), dtype=bool)
        for item in self.shapes_at(t):
            if item.height <= min_height:
                continue
            xmin, ymin, xmax, ymax = item.footprint_bounds()
            # Only the window of cells whose centres can fall inside the footprint is tested.
            ix0 = max(0, math.floor((xmin - x0) / res - 0.5))
            ix1 = min(nx, math.ceil((xmax - x0) / res - 0.5) + 1)
            iy0 = max(0, math.floor((ymin - y0) / res - 0.5))
            iy1 = min(ny, math.ceil((ymax - y0) / res - 0.5) + 1)
            if ix0 >= ix1 or iy0 >= iy1:
                continue
            xs = x0 + (np.arange(ix0, ix1) + 0.5) * res
            ys = y0 + (np.arange(iy0, iy1) + 0.5) * res
            grid[iy0:iy1, ix0:ix1] |= item.contains(xs[None, :], ys[:, None])
        return grid


def clustering_scene(seed: int = 0) -> World:
    """A 15 m x 15 m scene centred on the origin, after the paper's Fig. 7.

    Walls (a corridor side, an L-shaped corner, a short partition), piles of cardboard boxes
    (touching and rotated, so a pile is one obstacle), pedestrians (a pair walking side by side
    and single walkers), poles, bins and small clutter. The layout is fixed; `seed` jitters it
    and places the clutter, deterministically. A disc of 1 m around the origin (the robot) is
    kept clear.
    """
    seed = integer_at_least(seed, "seed", 0)
    rng = np.random.default_rng(seed)

    def jitter(scale: float = 0.15) -> float:
        return float(rng.uniform(-scale, scale))

    statics: list[Shape] = []
    # Walls: a long corridor side, an L-shaped corner and a short partition.
    statics.append(Box((0.0 + jitter(), 6.6 + jitter(0.05)), (13.0, 0.2), 0.0, 2.5))
    statics.append(Box((-6.4 + jitter(0.05), -3.0 + jitter()), (0.2, 7.0), 0.0, 2.5))
    statics.append(Box((-4.5 + jitter(), -6.4 + jitter(0.05)), (4.0, 0.2), 0.0, 2.5))
    statics.append(Box((4.8 + jitter(), -1.5 + jitter()), (3.0, 0.15), 0.6 + jitter(0.1), 1.2))
    # Piles of cardboard boxes: several boxes touching each other form one obstacle.
    for cx, cy in ((2.5, 3.5), (-3.0, 2.5), (3.5, -4.5)):
        cx, cy = cx + jitter(0.3), cy + jitter(0.3)
        base_yaw = float(rng.uniform(-0.6, 0.6))
        for k in range(int(rng.integers(3, 6))):
            size = (float(rng.uniform(0.4, 0.7)), float(rng.uniform(0.3, 0.6)))
            offset = (0.45 * (k % 3) + jitter(0.05), 0.4 * (k // 3) + jitter(0.05))
            c, s = math.cos(base_yaw), math.sin(base_yaw)
            center = (cx + c * offset[0] - s * offset[1], cy + s * offset[0] + c * offset[1])
            statics.append(Box(center, size, base_yaw + jitter(0.2), float(rng.uniform(0.3, 0.9))))
    # A table and poles and bins.
    statics.append(Box((-1.5 + jitter(), -4.0 + jitter()), (1.2, 0.7), 0.3 + jitter(0.2), 0.75))
    for cx, cy in ((1.5, -2.5), (5.5, 2.0), (-5.0, 4.5), (6.0, -6.0)):
        statics.append(Cylinder((cx + jitter(), cy + jitter()), 0.06 + jitter(0.02), 2.0))
    for cx, cy in ((-2.0, 5.2), (5.8, 5.5)):
        statics.append(Cylinder((cx + jitter(), cy + jitter()), 0.3 + jitter(0.05), 0.9))
    # Small clutter: low boxes and stones scattered over the floor, away from the robot.
    placed = 0
    while placed < 14:
        x, y = rng.uniform(-7.0, 7.0, size=2)
        if math.hypot(x, y) < 1.5:
            continue
        placed += 1
        if rng.random() < 0.6:
            size = (float(rng.uniform(0.08, 0.3)), float(rng.uniform(0.08, 0.3)))
            yaw = float(rng.uniform(-math.pi / 2, math.pi / 2))
            statics.append(Box((float(x), float(y)), size, yaw, float(rng.uniform(0.1, 0.4))))
        else:
            radius = float(rng.uniform(0.05, 0.15))
            statics.append(Cylinder((float(x), float(y)), radius, float(rng.uniform(0.1, 0.4))))

    pedestrians = (
        # Two people walking side by side, 0.6 m apart: close, but two obstacles.
        Pedestrian((-4.0 + jitter(), -1.0 + jitter()), (1.2, 0.1), 0.25, 1.75),
        Pedestrian((-4.0 + jitter(0.05), -1.6 + jitter(0.05)), (1.2, 0.1), 0.25, 1.65),
        # A fast walker crossing ahead of the robot, and a slow one the other way.
        Pedestrian((2.0 + jitter(), 1.8 + jitter()), (0.0, -1.5), 0.25, 1.8),
        Pedestrian((5.0 + jitter(), 4.0 + jitter()), (-0.6, 0.0), 0.22, 1.6),
    )
    return World(statics=tuple(statics), pedestrians=pedestrians)
