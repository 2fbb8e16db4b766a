"""A simulated 32-line spinning LiDAR (RoboSense-like) mounted on the robot.

Rays are cast, vectorised over the whole scan, against the ground (the plane z = 0, or the
world's terrain: slopes, ramps, curbs, drop-offs, rough ground; hexguide.sim.terrain) and the
world's upright boxes and cylinders (hexguide.sim.world). On a terrain the sensor stands
`mount_height` above the ground below the robot, and z in the body frame is measured from that
ground. Each scan is one instant: the rotation of the
head during the 0.1 s sweep is not simulated (no motion distortion), which matches clouds that
the driver has already de-skewed. Returns are reported in the robot's body frame: x forward,
y left, z up, origin on the ground below the robot centre, the sensor at (0, 0, mount_height).
A ray that hits nothing within max_range, or hits closer than min_range, gives a NaN row (a
no-return), as real drivers do for organised clouds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from .._validation import (
    finite,
    finite_tuple,
    in_interval,
    integer_at_least,
    non_negative,
    positive,
)
from .world import Box, Cylinder, Prism, World

Pose = Tuple[float, float, float]


@dataclass(frozen=True)
class LidarConfig:
    """Beam layout and error model. Defaults: 32 beams evenly from -16 to +15 degrees (1 degree
    apart), 1800 azimuth steps (0.2 degrees) at 10 Hz, so one scan has 57 600 rays."""

    n_beams: int = 32
    min_elevation_deg: float = -16.0
    max_elevation_deg: float = 15.0
    n_azimuth: int = 1800
    rate_hz: float = 10.0
    min_range: float = 0.4
    max_range: float = 30.0
    range_noise: float = 0.02  # standard deviation of the range error, metres
    dropout: float = 0.0  # probability that a return is lost (NaN) anyway
    mount_height: float = 0.5  # sensor origin above the ground, metres

    def __post_init__(self) -> None:
        integer_at_least(self.n_beams, "n_beams", 1)
        integer_at_least(self.n_azimuth, "n_azimuth", 1)
        lo = in_interval(self.min_elevation_deg, "min_elevation_deg", -90.0, 90.0, True, True)
        hi = in_interval(self.max_elevation_deg, "max_elevation_deg", -90.0, 90.0, True, True)
        if hi < lo or (self.n_beams > 1 and hi == lo):
            raise ValueError(
                "max_elevation_deg must be > min_elevation_deg (>= for one beam), "
                f"got {lo} and {hi}"
            )
        positive(self.rate_hz, "rate_hz")
        min_range = non_negative(self.min_range, "min_range")
        if positive(self.max_range, "max_range") <= min_range:
            raise ValueError(f"max_range must be > min_range, got {self.max_range}")
        non_negative(self.range_noise, "range_noise")
        in_interval(self.dropout, "dropout", 0.0, 1.0, False, True)
        positive(self.mount_height, "mount_height")

    @property
    def period(self) -> float:
        """Seconds between scans."""
        return 1.0 / self.rate_hz

    def elevations(self) -> NDArray[np.float64]:
        """Beam elevation angles in radians, lowest first."""
        return np.radians(np.linspace(self.min_elevation_deg, self.max_elevation_deg, self.n_beams))

    def azimuths(self) -> NDArray[np.float64]:
        """Azimuth of each firing in radians, counter-clockwise from the robot's x axis."""
        return np.arange(self.n_azimuth) * (2.0 * math.pi / self.n_azimuth)


def _pose(pose: Pose | Sequence[float]) -> Pose:
    x, y, theta = finite_tuple(pose, "pose", ("x", "y", "theta"))
    return x, y, theta


class Lidar:
    """A spinning multi-beam LiDAR; `scan(world, pose, t)` returns one sweep.

    The ray order is ring-major, like an organised cloud of `n_beams` rows (rings, lowest
    first) by `n_azimuth` columns: row `b * n_azimuth + a` is beam `b` at firing `a`.
    Neighbouring rows are neighbouring points on the ground, which keeps binning cache-friendly.
    """

    def __init__(self, config: LidarConfig | None = None, seed: int = 0) -> None:
        self.config = config if config is not None else LidarConfig()
        if not isinstance(self.config, LidarConfig):
            raise TypeError(f"config must be a LidarConfig, got {type(self.config).__name__}")
        self._rng = np.random.default_rng(integer_at_least(seed, "seed", 0))
        elevation = self.config.elevations()
        azimuth = self.config.azimuths()
        el, az = np.meshgrid(elevation, azimuth, indexing="ij")
        self._azimuth = az.ravel()
        # Unit ray directions in the body frame, (n_rays, 3).
        self._directions = np.stack(
            [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1
        ).reshape(-1, 3)

    @property
    def n_rays(self) -> int:
        return int(self._directions.shape[0])

    @property
    def directions(self) -> NDArray[np.float64]:
        """Unit ray directions in the body frame, (n_rays, 3) (read-only)."""
        view = self._directions.view()
        view.flags.writeable = False
        return view

    def ranges(
        self, world: World, pose: Pose | Sequence[float], t: float = 0.0
    ) -> NDArray[np.float64]:
        """Noise-free range of every ray to the first surface (inf where nothing is hit)."""
        if not isinstance(world, World):
            raise TypeError(f"world must be a World, got {type(world).__name__}")
        x, y, theta = _pose(pose)
        t = finite(t, "t")
        # The sensor's world height: shapes stand on z = 0 in the world frame.
        h = self.config.mount_height + world.ground_height(x, y)
        c, s = math.cos(theta), math.sin(theta)
        d = self._directions
        dx = c * d[:, 0] - s * d[:, 1]
        dy = s * d[:, 0] + c * d[:, 1]
        dz = d[:, 2]
        if world.terrain is None:
            best = np.full(self.n_rays, np.inf)
            down = dz < 0.0
            best[down] = -h / dz[down]
        else:
            best = world.terrain.cast((x, y, h), dx, dy, dz, self.config.max_range)
        for shape in world.shapes_at(t):
            rays = self._candidate_rays(shape, x, y, theta)
            if rays is None:
                continue
            if isinstance(shape, Box):
                hit = _box_hits(shape, x, y, h, dx[rays], dy[rays], dz[rays])
            elif isinstance(shape, Prism):
                hit = _prism_hits(shape, x, y, h, dx[rays], dy[rays], dz[rays])
            else:
                hit = _cylinder_hits(shape, x, y, h, dx[rays], dy[rays], dz[rays])
            if isinstance(rays, slice):
                np.minimum(best[rays], hit, out=best[rays])
            else:
                best[rays] = np.minimum(best[rays], hit)
        return best

    def scan(
        self,
        world: World,
        pose: Pose | Sequence[float],
        t: float = 0.0,
        frame: str = "body",
    ) -> NDArray[np.float32]:
        """One sweep as an (n_rays, 3) float32 array; NaN rows are no-returns.

        `frame` is "body" (default; z above the ground) or "world" (the pose applied).
        """
        if frame not in ("body", "world"):
            raise ValueError(f"frame must be 'body' or 'world', got {frame!r}")
        cfg = self.config
        x, y, theta = _pose(pose)
        r = self.ranges(world, (x, y, theta), t)
        valid = (r >= cfg.min_range) & (r <= cfg.max_range)
        if cfg.range_noise > 0.0:
            r = r + self._rng.normal(0.0, cfg.range_noise, size=r.shape)
        if cfg.dropout > 0.0:
            valid &= self._rng.random(r.shape) >= cfg.dropout
        r = np.where(valid, r, 0.0)
        points = self._directions * r[:, None]
        points[:, 2] += cfg.mount_height
        if frame == "world":
            c, s = math.cos(theta), math.sin(theta)
            px = c * points[:, 0] - s * points[:, 1] + x
            py = s * points[:, 0] + c * points[:, 1] + y
            points[:, 0], points[:, 1] = px, py
            points[:, 2] += world.ground_height(x, y)
        points[~valid] = np.nan
        return points.astype(np.float32)

    def _candidate_rays(
        self, shape: Box | Cylinder | Prism, x: float, y: float, theta: float
    ) -> slice | NDArray[np.intp] | None:
        """The rays whose azimuth can meet the shape's bounding circle (None if none can)."""
        xmin, ymin, xmax, ymax = shape.footprint_bounds()
        cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
        radius = 0.5 * math.hypot(xmax - xmin, ymax - ymin)
        distance = math.hypot(cx - x, cy - y)
        if distance - radius > self.config.max_range:
            return None
        if distance <= radius * 1.0001 + 1e-9:
            return slice(None)
        half = math.asin(min(1.0, radius / distance)) + 2.0 * math.pi / self.config.n_azimuth
        centre = math.atan2(cy - y, cx - x) - theta
        n_az = self.config.n_azimuth
        step = 2.0 * math.pi / n_az
        first = math.floor((centre - half) / step)
        last = math.ceil((centre + half) / step)
        firings = np.arange(first, last + 1) % n_az
        n_beams = self.config.n_beams
        return (np.arange(n_beams)[:, None] * n_az + firings[None, :]).ravel()


def _box_hits(
    box: Box,
    x: float,
    y: float,
    h: float,
    dx: NDArray[np.float64],
    dy: NDArray[np.float64],
    dz: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Entry distance of rays from (x, y, h) into an upright box (slab method); inf if missed
    or if the sensor is inside the box."""
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    ox, oy = x - box.center[0], y - box.center[1]
    # Ray origin and direction in the box frame.
    u0, v0 = c * ox + s * oy, -s * ox + c * oy
    du, dv = c * dx + s * dy, -s * dx + c * dy
    hu, hv = 0.5 * box.size[0], 0.5 * box.size[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_near = np.full(dx.shape, -np.inf)
        t_far = np.full(dx.shape, np.inf)
        for origin, direction, lo, hi in (
            (u0, du, -hu, hu),
            (v0, dv, -hv, hv),
            (h, dz, 0.0, box.height),
        ):
            t1 = (lo - origin) / direction
            t2 = (hi - origin) / direction
            # A ray parallel to a slab: inside it for all t, or never.
            parallel = direction == 0.0
            inside = lo <= origin <= hi
            t1 = np.where(parallel, -np.inf if inside else np.inf, t1)
            t2 = np.where(parallel, np.inf if inside else -np.inf, t2)
            t_near = np.maximum(t_near, np.minimum(t1, t2))
            t_far = np.minimum(t_far, np.maximum(t1, t2))
    hit = (t_near <= t_far) & (t_near > 0.0)
    return np.where(hit, t_near, np.inf)


def _cylinder_hits(
    cylinder: Cylinder,
    x: float,
    y: float,
    h: float,
    dx: NDArray[np.float64],
    dy: NDArray[np.float64],
    dz: NDArray[np.float64],
) -> NDArray[np.float64]:
    """First distance at which rays from (x, y, h) meet an upright cylinder's side or top; inf
    if missed or if the sensor is inside it."""
    ox, oy = x - cylinder.center[0], y - cylinder.center[1]
    r2 = cylinder.radius**2
    a = dx * dx + dy * dy
    b = 2.0 * (ox * dx + oy * dy)
    c = ox * ox + oy * oy - r2
    result = np.full(dx.shape, np.inf)
    if c <= 0.0:
        return result  # the sensor is inside the footprint
    disc = b * b - 4.0 * a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        t_side = (-b - np.sqrt(disc)) / (2.0 * a)
    z_side = h + t_side * dz
    side = (
        (disc >= 0.0) & (a > 0.0) & (t_side > 0.0) & (z_side >= 0.0) & (z_side <= cylinder.height)
    )
    result = np.where(side, t_side, result)
    if h > cylinder.height:
        with np.errstate(divide="ignore", invalid="ignore"):
            t_top = (cylinder.height - h) / dz
            px, py = ox + t_top * dx, oy + t_top * dy
            top = (dz < 0.0) & (px * px + py * py <= r2)
        result = np.where(top & (t_top < result), t_top, result)
    return result


def _prism_hits(
    prism: Prism,
    x: float,
    y: float,
    h: float,
    dx: NDArray[np.float64],
    dy: NDArray[np.float64],
    dz: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Entry distance of rays from (x, y, h) into an upright convex prism (Cyrus-Beck clipping
    against each edge's half-plane and the height slab); inf if missed or if the sensor is
    inside the prism."""
    a = np.array(prism.vertices)
    e = np.roll(a, -1, axis=0) - a
    t_near = np.full(dx.shape, -np.inf)
    t_far = np.full(dx.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for (ax, ay), (ex, ey) in zip(a, e):
            # inside where the outward normal (ey, -ex) . (p - a) <= 0
            n0 = ey * (x - ax) - ex * (y - ay)
            nd = ey * dx - ex * dy
            t = -n0 / nd
            entering = nd < 0.0
            parallel = nd == 0.0
            t_near = np.where(entering, np.maximum(t_near, t), t_near)
            t_far = np.where(~entering & ~parallel, np.minimum(t_far, t), t_far)
            if n0 > 0.0:
                t_far = np.where(parallel, -np.inf, t_far)
        t1 = (0.0 - h) / dz
        t2 = (prism.height - h) / dz
        flat = dz == 0.0
        inside_z = 0.0 <= h <= prism.height
        lo = np.where(flat, -np.inf if inside_z else np.inf, np.minimum(t1, t2))
        hi = np.where(flat, np.inf if inside_z else -np.inf, np.maximum(t1, t2))
    t_near = np.maximum(t_near, lo)
    t_far = np.minimum(t_far, hi)
    hit = (t_near <= t_far) & (t_near > 0.0)
    return np.where(hit, t_near, np.inf)
