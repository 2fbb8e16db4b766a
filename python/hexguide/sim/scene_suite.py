"""Random evaluation scenes with ground truth for the perception front end, built for the
MuJoCo LiDAR (`hexguide.sim.mujoco_lidar`), independent of the project's own simulator.

A scene has one kind of ground -- flat, sloped (a tilted plane or a ramp of up to 1:12, rising
or falling) or rough (a triangle mesh of a smoothed random field within +-2 cm) -- and, around
a robot that walks a short straight path through it: posts, people (some walking), benches
(a seat on legs), a wall seen at a grazing angle, an L-shaped corner, curbs (raised strips of
0.10-0.30 m) and, on flat ground, a drop-off (the robot's level ends at an edge and the ground
beyond is 0.10-0.30 m lower). Each obstacle knows its footprint, so coverage, misses, false
obstacles and lost free space can be measured exactly; a drop-off's obstacle is its edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, List, Optional, Tuple

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from .._validation import integer_at_least
from .mujoco_lidar import BEAM_LAYOUTS, Geom, SensorModel

__all__ = ["GROUNDS", "SuiteObstacle", "SuiteScene", "make_scene"]

GROUNDS = ("flat", "sloped", "rough")

Region = Callable[[NDArray[np.float64], NDArray[np.float64], float], NDArray[np.bool_]]


def _yaw_quat(yaw: float) -> Tuple[float, float, float, float]:
    return (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))


def _tilt_quat(gx: float, gy: float) -> Tuple[float, float, float, float]:
    """The rotation taking +z to the normal of the plane z = gx x + gy y."""
    normal = np.array([-gx, -gy, 1.0])
    normal /= np.linalg.norm(normal)
    axis = np.cross([0.0, 0.0, 1.0], normal)
    sin = float(np.linalg.norm(axis))
    if sin < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    angle = math.atan2(sin, float(normal[2]))
    axis = axis / sin
    h = 0.5 * angle
    return (math.cos(h), *(float(v) * math.sin(h) for v in axis))  # type: ignore[return-value]


def _box_edge_distance(
    x: NDArray[np.float64], y: NDArray[np.float64], center, half, yaw: float
) -> NDArray[np.float64]:
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = x - center[0], y - center[1]
    u = np.abs(c * dx + s * dy) - half[0]
    v = np.abs(c * dy - s * dx) - half[1]
    outside = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
    return np.where((u <= 0.0) & (v <= 0.0), -np.maximum(u, v), outside)


def _in_box(
    x: NDArray[np.float64], y: NDArray[np.float64], center, half, yaw: float
) -> NDArray[np.bool_]:
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = x - center[0], y - center[1]
    return (np.abs(c * dx + s * dy) <= half[0]) & (np.abs(c * dy - s * dx) <= half[1])


@dataclass(frozen=True)
class SuiteObstacle:
    """Ground truth of one obstacle. `occupies(x, y, t)` is its footprint at time t (a drop-off
    occupies the lower ground beyond its edge). For a step (a curb, a drop-off) `edge(x, y)` is
    the horizontal distance to its edge: what makes a step an obstacle is the edge, and the top
    of a wide curb or the platform before a drop is ground to walk on."""

    kind: str
    occupies: Region = field(repr=False)
    edge: Optional[Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]] = (
        field(default=None, repr=False)
    )
    moving: bool = False


@dataclass(frozen=True)
class SuiteScene:
    """A scene: the MuJoCo geoms (labels index `obstacles`), the ground height, the sensor, the
    robot's start pose and forward speed, and how the people move (obstacle index -> start
    (x, y, z) and velocity)."""

    seed: int
    ground: str
    geoms: Tuple[Geom, ...] = field(repr=False)
    obstacles: Tuple[SuiteObstacle, ...] = field(repr=False)
    height: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]] = field(
        repr=False
    )
    sensor: SensorModel = field(default_factory=SensorModel)
    start: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    speed: float = 0.5
    walkers: Tuple[Tuple[int, Tuple[float, float, float], Tuple[float, float]], ...] = ()

    def pose(self, t: float) -> Tuple[float, float, float]:
        x, y, theta = self.start
        return (x + self.speed * t * math.cos(theta), y + self.speed * t * math.sin(theta), theta)

    def ground_height(self, x: float, y: float) -> float:
        return float(self.height(np.array([x]), np.array([y]))[0])


class _Builder:
    def __init__(self, rng: np.random.Generator, ground: str) -> None:
        self.rng = rng
        self.ground = ground
        self.geoms: List[Geom] = []
        self.obstacles: List[SuiteObstacle] = []
        self.walkers: List[Tuple[int, Tuple[float, float, float], Tuple[float, float]]] = []
        self.taken: List[Tuple[float, float, float]] = []  # (x, y, radius) of placed obstacles

    def uniform(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def free(self, x: float, y: float, radius: float, keep_clear: Callable[..., bool]) -> bool:
        if not keep_clear(x, y, radius):
            return False
        return all(math.hypot(x - ox, y - oy) > radius + r + 0.4 for ox, oy, r in self.taken)

    def add(self, obstacle: SuiteObstacle, geoms: List[Geom], where: Tuple[float, float, float]):
        index = len(self.obstacles)
        self.obstacles.append(obstacle)
        for g in geoms:
            self.geoms.append(
                Geom(g.kind, g.size, g.pos, g.quat, index, g.mocap, g.vertices, g.faces)
            )
        self.taken.append(where)
        return index


def _rough_field(
    rng: np.random.Generator, extent: float, spacing: float, amplitude: float
) -> Tuple[NDArray[np.float64], float, float]:
    """Smoothed white noise on a grid, scaled so its largest magnitude is `amplitude`."""
    n = round(2 * extent / spacing) + 1
    noise = rng.normal(0.0, 1.0, (n, n))
    smooth = gaussian_filter(noise, sigma=rng.uniform(1.5, 4.0), mode="wrap")
    smooth *= amplitude / np.abs(smooth).max()
    return smooth, -extent, spacing


def _mesh_tiles(field_z: NDArray[np.float64], x0: float, spacing: float, tile: int) -> List[Geom]:
    """The field as triangle-mesh tiles of `tile` x `tile` quads (two triangles each, split
    along the (i, j) -> (i + 1, j + 1) diagonal)."""
    n = field_z.shape[0]
    geoms = []
    for i0 in range(0, n - 1, tile):
        for j0 in range(0, n - 1, tile):
            i1, j1 = min(i0 + tile, n - 1), min(j0 + tile, n - 1)
            rows, cols = i1 - i0 + 1, j1 - j0 + 1
            jj, ii = np.meshgrid(np.arange(cols), np.arange(rows))
            vertices = np.stack(
                [jj * spacing, ii * spacing, field_z[i0 : i1 + 1, j0 : j1 + 1]], axis=-1
            ).reshape(-1, 3)
            a = (ii[:-1, :-1] * cols + jj[:-1, :-1]).ravel()
            faces = np.stack(
                [
                    np.stack([a, a + 1, a + cols + 1], axis=-1),
                    np.stack([a, a + cols + 1, a + cols], axis=-1),
                ],
                axis=1,
            ).reshape(-1, 3)
            geoms.append(
                Geom(
                    "mesh",
                    (),
                    (x0 + j0 * spacing, x0 + i0 * spacing, 0.0),
                    vertices=vertices,
                    faces=faces,
                )
            )
    return geoms


def _mesh_height(
    field_z: NDArray[np.float64], x0: float, spacing: float
) -> Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]:
    n = field_z.shape[0]

    def height(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        fx = np.clip((np.asarray(x, dtype=np.float64) - x0) / spacing, 0.0, n - 1.000001)
        fy = np.clip((np.asarray(y, dtype=np.float64) - x0) / spacing, 0.0, n - 1.000001)
        j, i = np.floor(fx).astype(int), np.floor(fy).astype(int)
        u, v = fx - j, fy - i
        z00 = field_z[i, j]
        z01 = field_z[i, j + 1]
        z10 = field_z[i + 1, j]
        z11 = field_z[i + 1, j + 1]
        # The two triangles of each quad: below the diagonal (u >= v) and above it.
        lower = z00 + u * (z01 - z00) + v * (z11 - z01)
        upper = z00 + v * (z10 - z00) + u * (z11 - z10)
        return np.where(u >= v, lower, upper)

    return height


def make_scene(seed: int, ground: Optional[str] = None) -> SuiteScene:
    """A random scene, deterministic for a seed; `ground` is drawn when not given."""
    seed = integer_at_least(seed, "seed", 0)
    rng = np.random.default_rng(seed)
    if ground is None:
        ground = GROUNDS[seed % 3]
    if ground not in GROUNDS:
        raise ValueError(f"ground must be one of {GROUNDS}, got {ground!r}")
    b = _Builder(rng, ground)
    theta = b.uniform(-math.pi, math.pi)
    speed = b.uniform(0.3, 0.8)
    duration = 1.2
    heading = np.array([math.cos(theta), math.sin(theta)])
    travel = speed * duration

    def keep_clear(x: float, y: float, radius: float) -> bool:
        """Away from the robot's path (a 0.8 m corridor beyond its footprint)."""
        p = np.array([x, y])
        along = float(np.clip(p @ heading, 0.0, travel + 0.5))
        return float(np.hypot(*(p - along * heading))) > radius + 0.9

    layouts = sorted(BEAM_LAYOUTS)
    layout = layouts[int(rng.integers(len(layouts)))]
    step = float(
        rng.choice([0.2, 0.25, 0.35, 0.4] if layout == "uniform-64" else [0.1, 0.2, 0.25, 0.4])
    )
    sensor = SensorModel(
        layout=layout,
        azimuth_step_deg=step,
        mount_height=b.uniform(0.45, 0.6),
        range_noise=b.uniform(0.005, 0.02),
        range_noise_per_m=b.uniform(0.0, 0.003),
        dropout=b.uniform(0.0, 0.05),
    )

    # The ground.
    height: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]
    base_geoms: List[Geom] = []
    if ground == "flat":
        base_geoms.append(Geom("plane", (40.0, 40.0, 1.0), (0.0, 0.0, 0.0)))

        def height(x, y):
            return np.zeros(np.broadcast(x, y).shape)

    elif ground == "sloped":
        slope = b.uniform(0.02, 1.0 / 12.0)
        direction = b.uniform(-math.pi, math.pi)
        gx, gy = slope * math.cos(direction), slope * math.sin(direction)
        if rng.random() < 0.5:
            # The whole ground tilted through the robot's start.
            base_geoms.append(Geom("plane", (40.0, 40.0, 1.0), (0.0, 0.0, 0.0), _tilt_quat(gx, gy)))

            def height(x, y, gx=gx, gy=gy):
                return gx * np.asarray(x) + gy * np.asarray(y)

        else:
            # Flat, then a ramp from a foot line 1.5-5 m away, rising or falling: open
            # triangle meshes (rays only ever come from above), the lower ground a plane.
            foot = b.uniform(1.5, 5.0)
            sign = 1.0 if rng.random() < 0.5 else -1.0
            u = np.array([math.cos(direction), math.sin(direction)])
            v = np.array([-u[1], u[0]])
            length = 12.0
            top = sign * slope * length

            def quad(a0: float, a1: float, z0: float, z1: float) -> Geom:
                corners = [
                    a0 * u - 40.0 * v,
                    a1 * u - 40.0 * v,
                    a1 * u + 40.0 * v,
                    a0 * u + 40.0 * v,
                ]
                vertices = np.array(
                    [[c[0], c[1], z] for c, z in zip(corners, (z0, z1, z1, z0))], dtype=float
                )
                return Geom(
                    "mesh",
                    (),
                    (0.0, 0.0, 0.0),
                    vertices=vertices,
                    faces=np.array([[0, 1, 2], [0, 2, 3]]),
                )

            if sign > 0:
                base_geoms.append(Geom("plane", (40.0, 40.0, 1.0), (0.0, 0.0, 0.0)))
            else:
                base_geoms.append(quad(-40.0, foot, 0.0, 0.0))
                base_geoms.append(Geom("plane", (40.0, 40.0, 1.0), (0.0, 0.0, top)))
            base_geoms.append(quad(foot, foot + length, 0.0, top))
            base_geoms.append(quad(foot + length, 40.0, top, top))

            def height(x, y, u=u, foot=foot, rise=sign * slope, length=length):
                along = np.asarray(x) * u[0] + np.asarray(y) * u[1] - foot
                return rise * np.clip(along, 0.0, length)

    else:
        amplitude = b.uniform(0.01, 0.02)
        field_z, x0, spacing = _rough_field(rng, 12.0, 0.1, amplitude)
        base_geoms.extend(_mesh_tiles(field_z, x0, spacing, 20))
        base_geoms.append(Geom("plane", (40.0, 40.0, 1.0), (0.0, 0.0, -amplitude - 0.01)))
        height = _mesh_height(field_z, x0, spacing)
    b.geoms.extend(base_geoms)

    def base(x: float, y: float, radius: float) -> Tuple[float, float]:
        """The lowest and the centre ground height under a footprint."""
        angles = np.linspace(0.0, 2 * math.pi, 9)
        xs = np.concatenate([[x], x + radius * np.cos(angles)])
        ys = np.concatenate([[y], y + radius * np.sin(angles)])
        zs = height(xs, ys)
        return float(zs.min()) - 0.05, float(zs[0])

    def place(radius: float, near: float, far: float, tries: int = 60):
        for _ in range(tries):
            r = b.uniform(near, far)
            a = b.uniform(-math.pi, math.pi)
            x, y = r * math.cos(a), r * math.sin(a)
            if b.free(x, y, radius, keep_clear):
                return x, y
        return None

    def static_region(center, half, yaw) -> Region:
        return lambda x, y, t: _in_box(x, y, center, half, yaw)

    # Posts.
    for _ in range(int(rng.integers(2, 5))):
        radius = b.uniform(0.03, 0.12)
        spot = place(radius, 1.2, 8.0)
        if spot is None:
            continue
        top = b.uniform(0.8, 2.5)
        low, mid = base(spot[0], spot[1], radius)
        half = 0.5 * (mid + top - low)
        b.add(
            SuiteObstacle(
                "post",
                (lambda c, r: lambda x, y, t: np.hypot(x - c[0], y - c[1]) <= r)(spot, radius),
            ),
            [Geom("cylinder", (radius, half), (spot[0], spot[1], low + half))],
            (spot[0], spot[1], radius),
        )
    # People, half of them walking.
    for _ in range(int(rng.integers(1, 4))):
        radius = b.uniform(0.2, 0.28)
        spot = place(radius + 1.0, 1.5, 8.0)
        if spot is None:
            continue
        tall = b.uniform(1.5, 1.9)
        low, mid = base(spot[0], spot[1], radius)
        velocity = (0.0, 0.0)
        if rng.random() < 0.5:
            direction = b.uniform(-math.pi, math.pi)
            walk = b.uniform(0.5, 1.5)
            velocity = (walk * math.cos(direction), walk * math.sin(direction))
        z = mid + 0.5 * tall
        geom = Geom("capsule", (radius, 0.5 * tall - radius), (spot[0], spot[1], z), mocap=True)

        def person(c, v, r):
            return lambda x, y, t: np.hypot(x - c[0] - v[0] * t, y - c[1] - v[1] * t) <= r

        index = b.add(
            SuiteObstacle("person", person(spot, velocity, radius), moving=velocity != (0.0, 0.0)),
            [geom],
            (spot[0], spot[1], radius + 1.0),
        )
        b.walkers.append((index, (spot[0], spot[1], z), velocity))
    # Benches: a seat on two legs.
    for _ in range(int(rng.integers(0, 3))):
        length, depth = b.uniform(1.2, 2.0), b.uniform(0.35, 0.5)
        spot = place(0.5 * length, 1.5, 7.0)
        if spot is None:
            continue
        yaw = b.uniform(-math.pi, math.pi)
        seat = b.uniform(0.42, 0.48)
        low, mid = base(spot[0], spot[1], 0.5 * length)
        c, s = math.cos(yaw), math.sin(yaw)
        geoms = [
            Geom(
                "box",
                (0.5 * length, 0.5 * depth, 0.03),
                (spot[0], spot[1], mid + seat - 0.03),
                _yaw_quat(yaw),
            )
        ]
        for end in (-1.0, 1.0):
            lx = spot[0] + end * (0.5 * length - 0.05) * c
            ly = spot[1] + end * (0.5 * length - 0.05) * s
            leg = 0.5 * (mid + seat - 0.06 - low)
            geoms.append(Geom("box", (0.03, 0.5 * depth, leg), (lx, ly, low + leg), _yaw_quat(yaw)))
        b.add(
            SuiteObstacle("bench", static_region(spot, (0.5 * length, 0.5 * depth), yaw)),
            geoms,
            (spot[0], spot[1], 0.5 * length),
        )
    # A wall seen at a grazing angle: nearly parallel to the robot's path, beside it.
    if rng.random() < 0.6:
        length = b.uniform(3.0, 9.0)
        side = 1.0 if rng.random() < 0.5 else -1.0
        offset = side * b.uniform(1.2, 3.0)
        along = b.uniform(-1.0, 4.0)
        yaw = theta + b.uniform(-0.15, 0.15)
        centre = along * heading + offset * np.array([-heading[1], heading[0]])
        thick = b.uniform(0.1, 0.25)
        wall_height = b.uniform(1.0, 2.5)
        if b.free(float(centre[0]), float(centre[1]), 0.0, lambda *a: True):
            low, mid = base(float(centre[0]), float(centre[1]), 0.5 * length)
            half_h = 0.5 * (mid + wall_height - low)
            b.add(
                SuiteObstacle("wall", static_region(centre, (0.5 * length, 0.5 * thick), yaw)),
                [
                    Geom(
                        "box",
                        (0.5 * length, 0.5 * thick, half_h),
                        (centre[0], centre[1], low + half_h),
                        _yaw_quat(yaw),
                    )
                ],
                (float(centre[0]), float(centre[1]), 0.5 * length),
            )
    # An L-shaped corner: two walls meeting at a right angle, one obstacle.
    if rng.random() < 0.6:
        leg_a, leg_b = b.uniform(1.5, 4.0), b.uniform(1.5, 4.0)
        thick = b.uniform(0.1, 0.25)
        reach = 0.5 * math.hypot(leg_a, leg_b)
        spot = place(reach, 2.0 + reach, 7.0 + reach)
        if spot is not None:
            yaw = b.uniform(-math.pi, math.pi)
            c, s = math.cos(yaw), math.sin(yaw)
            corner = (
                np.array(spot) - 0.5 * leg_a * np.array([c, s]) - 0.5 * leg_b * np.array([-s, c])
            )
            wall_height = b.uniform(1.0, 2.5)
            low, mid = base(spot[0], spot[1], reach)
            half_h = 0.5 * (mid + wall_height - low)
            centre_a = corner + 0.5 * leg_a * np.array([c, s])
            centre_b = corner + 0.5 * leg_b * np.array([-s, c])
            region_a = static_region(centre_a, (0.5 * leg_a, 0.5 * thick), yaw)
            region_b = static_region(centre_b, (0.5 * thick, 0.5 * leg_b), yaw)
            b.add(
                SuiteObstacle(
                    "l-shape", lambda x, y, t, a=region_a, b=region_b: a(x, y, t) | b(x, y, t)
                ),
                [
                    Geom(
                        "box",
                        (0.5 * leg_a, 0.5 * thick, half_h),
                        (centre_a[0], centre_a[1], low + half_h),
                        _yaw_quat(yaw),
                    ),
                    Geom(
                        "box",
                        (0.5 * thick, 0.5 * leg_b, half_h),
                        (centre_b[0], centre_b[1], low + half_h),
                        _yaw_quat(yaw),
                    ),
                ],
                (spot[0], spot[1], reach),
            )
    # Curbs: raised strips 0.10-0.30 m high.
    for _ in range(int(rng.integers(1, 3))):
        length, width = b.uniform(2.0, 6.0), b.uniform(0.3, 2.0)
        reach = 0.5 * math.hypot(length, width)
        spot = place(reach, 1.0 + reach, 6.0 + reach)
        if spot is None:
            continue
        yaw = b.uniform(-math.pi, math.pi)
        rise = b.uniform(0.10, 0.30)
        low, mid = base(spot[0], spot[1], reach)
        half_h = 0.5 * (mid + rise - low)
        size = (0.5 * length, 0.5 * width)
        b.add(
            SuiteObstacle(
                "curb",
                static_region(spot, size, yaw),
                edge=lambda x, y, c=spot, h=size, a=yaw: _box_edge_distance(x, y, c, h, a),
            ),
            [
                Geom(
                    "box",
                    (0.5 * length, 0.5 * width, half_h),
                    (spot[0], spot[1], low + half_h),
                    _yaw_quat(yaw),
                )
            ],
            (spot[0], spot[1], reach),
        )
    # A drop-off on flat ground: the robot's level ends at an edge, the ground beyond is lower.
    if ground == "flat" and rng.random() < 0.6:
        depth = b.uniform(0.10, 0.30)
        edge = b.uniform(1.5, 6.0)
        direction = b.uniform(-math.pi, math.pi)
        u = np.array([math.cos(direction), math.sin(direction)])
        # Ahead of the robot's path end, or beside it: keep the path on the upper level.
        along_path = float(u @ heading) * travel
        edge = max(edge, along_path + 1.2) if along_path > 0 else edge
        # Replace the flat plane: the upper level is a slab ending at the edge.
        b.geoms = [g for g in b.geoms if g.kind != "plane"]
        centre = (edge - 20.0) * u
        upper = Geom("box", (20.0, 40.0, 1.0), (centre[0], centre[1], -1.0), _yaw_quat(direction))
        lower = Geom("plane", (40.0, 40.0, 1.0), (0.0, 0.0, -depth))

        def beyond(x, y, t, u=u, edge=edge):
            return np.asarray(x) * u[0] + np.asarray(y) * u[1] > edge

        def to_edge(x, y, u=u, edge=edge):
            return np.abs(np.asarray(x) * u[0] + np.asarray(y) * u[1] - edge)

        index = b.add(SuiteObstacle("drop-off", beyond, edge=to_edge), [], (0.0, 0.0, 0.0))
        b.taken.pop()
        # The upper slab's top is the drop-off's: its returns near the edge are the lip's.
        b.geoms.insert(0, Geom(upper.kind, upper.size, upper.pos, upper.quat, index))
        b.geoms.insert(1, lower)
        lower_height = -depth

        def height(x, y, u=u, edge=edge, lower_height=lower_height):
            along = np.asarray(x) * u[0] + np.asarray(y) * u[1]
            return np.where(along > edge, lower_height, 0.0)

        # Obstacles must stand on the upper level; drop those beyond the edge.
        keep = [
            i for i, o in enumerate(b.obstacles) if i == index or not _beyond_edge(b, i, u, edge)
        ]
        _keep_obstacles(b, keep)

    walkers = tuple(b.walkers)
    return SuiteScene(
        seed=seed,
        ground=ground,
        geoms=tuple(b.geoms),
        obstacles=tuple(b.obstacles),
        height=height,
        sensor=sensor,
        start=(0.0, 0.0, theta),
        speed=speed,
        walkers=walkers,
    )


def _beyond_edge(b: _Builder, index: int, u: NDArray[np.float64], edge: float) -> bool:
    for g in b.geoms:
        if g.label == index and float(np.asarray(g.pos[:2]) @ u) > edge - 0.8:
            return True
    return False


def _keep_obstacles(b: _Builder, keep: List[int]) -> None:
    """Removes the obstacles not in `keep` and their geoms, renumbering the labels."""
    new_index = {old: new for new, old in enumerate(keep)}
    geoms = []
    for g in b.geoms:
        if g.label >= 0 and g.label not in new_index:
            continue
        label = new_index[g.label] if g.label >= 0 else -1
        geoms.append(Geom(g.kind, g.size, g.pos, g.quat, label, g.mocap, g.vertices, g.faces))
    walkers = [
        (new_index[index], start, velocity)
        for index, start, velocity in b.walkers
        if index in new_index
    ]
    b.geoms = geoms
    b.obstacles = [b.obstacles[i] for i in keep]
    b.walkers = walkers
