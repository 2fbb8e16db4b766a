"""A second, independent LiDAR simulator: MuJoCo's ray caster (`mujoco.mj_multiRay`) against a
scene of MuJoCo geoms (planes, boxes, cylinders, capsules and triangle meshes), with beam
layouts, azimuth steps, range noise and dropout that differ from `hexguide.sim.lidar`.

It shares no code and no conventions with the project's own simulator (`hexguide.sim.lidar`:
numpy slab tests and a height-field march): geoms are given by half-sizes and (w, x, y, z)
quaternions, terrain is a set of tilted planes, boxes and meshes, rays are cast by MuJoCo's C
kernels, and the cloud is firing-major (all beams of one azimuth, then the next). The
perception front end is evaluated on it (`hexguide run perception-scenes`) so that it is not
checked against the simulator it was developed with.

Every return carries the id of the geom it hit, which the scene maps to its ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from .._validation import finite_tuple, in_interval, integer_at_least, non_negative, positive

__all__ = ["BEAM_LAYOUTS", "Geom", "MujocoLidar", "MujocoScan", "SensorModel", "build_model"]


def _spaced(low: float, high: float, count: int) -> Tuple[float, ...]:
    return tuple(float(v) for v in np.linspace(low, high, count))


#: Elevation angles (degrees) of common beam layouts.
BEAM_LAYOUTS: Dict[str, Tuple[float, ...]] = {
    # 32 beams 1 degree apart, like the project's simulator
    "uniform-32": _spaced(-16.0, 15.0, 32),
    # 16 beams 2 degrees apart
    "uniform-16": _spaced(-15.0, 15.0, 16),
    # 32 beams dense near the horizon, sparse below and above
    "gradient-32": (
        -25.0,
        -19.6,
        -15.6,
        -12.6,
        -10.4,
        -8.8,
        -7.6,
        -6.6,
        -5.8,
        -5.1,
        -4.5,
        -3.9,
        -3.4,
        *_spaced(-2.9, 2.9, 14),
        3.6,
        5.0,
        7.0,
        10.0,
        15.0,
    ),
    # 64 beams over +-16.6 degrees
    "uniform-64": _spaced(-16.6, 16.6, 64),
}


@dataclass(frozen=True)
class Geom:
    """One MuJoCo geom of a scene. `kind` is "plane", "box", "cylinder", "capsule" or "mesh";
    `size` the MuJoCo half-sizes (box: 3; cylinder and capsule: radius, half-length; plane: 3),
    `quat` (w, x, y, z); a mesh gives `vertices` (k, 3) and `faces` (f, 3) in its own frame.
    `mocap` geoms belong to a body moved between scans (pedestrians). `label` is the ground
    truth: -1 for the ground, otherwise the obstacle's index in the scene."""

    kind: str
    size: Tuple[float, ...]
    pos: Tuple[float, float, float]
    quat: Tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    label: int = -1
    mocap: bool = False
    vertices: Optional[NDArray[np.float64]] = None
    faces: Optional[NDArray[np.int64]] = None


def _numbers(values: Sequence[float]) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def build_model(geoms: Sequence[Geom]) -> Tuple[Any, NDArray[np.int64], List[int]]:
    """The MjModel of the geoms, the label of each MuJoCo geom id, and the body id of each
    mocap geom (in order)."""
    import mujoco

    assets: List[str] = []
    static: List[str] = []
    moving: List[str] = []
    for i, g in enumerate(geoms):
        if g.kind not in ("plane", "box", "cylinder", "capsule", "mesh"):
            raise ValueError(f"geoms[{i}].kind must be a MuJoCo geom type, got {g.kind!r}")
        if g.kind == "mesh":
            if g.vertices is None or g.faces is None:
                raise ValueError(f"geoms[{i}] is a mesh without vertices and faces")
            # MuJoCo also builds each mesh's convex hull (for collisions, unused here), which a
            # flat or nearly flat surface does not have: one vertex below it, in no face,
            # gives the hull a volume without changing what rays hit.
            vertices = np.asarray(g.vertices, dtype=float)
            below = vertices.mean(axis=0) - (0.0, 0.0, 0.5)
            vertices = np.vstack([vertices, below])
            assets.append(
                f'<mesh name="m{i}" inertia="shell" vertex="{_numbers(np.ravel(vertices))}" '
                f'face="{" ".join(str(int(f)) for f in np.ravel(g.faces))}"/>'
            )
            shape = f'type="mesh" mesh="m{i}"'
        else:
            shape = f'type="{g.kind}" size="{_numbers(g.size)}"'
        if g.mocap:
            moving.append(
                f'<body name="b{i}" mocap="true" pos="{_numbers(g.pos)}" quat="{_numbers(g.quat)}">'
                f'<geom name="g{i}" {shape}/></body>'
            )
        else:
            static.append(
                f'<geom name="g{i}" {shape} pos="{_numbers(g.pos)}" quat="{_numbers(g.quat)}"/>'
            )
    xml = (
        '<mujoco><compiler angle="radian"/><asset>'
        + "".join(assets)
        + "</asset><worldbody>"
        + "".join(static)
        + "".join(moving)
        + "</worldbody></mujoco>"
    )
    model = mujoco.MjModel.from_xml_string(xml)
    labels = np.full(model.ngeom, -1, dtype=np.int64)
    for i, g in enumerate(geoms):
        labels[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"g{i}")] = g.label
    bodies = [
        int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"b{i}"))
        for i, g in enumerate(geoms)
        if g.mocap
    ]
    return model, labels, bodies


@dataclass(frozen=True)
class SensorModel:
    """Beam layout and error model of the MuJoCo LiDAR.

    layout: a key of BEAM_LAYOUTS; azimuth_step_deg: the angle between firings; mount_height:
    the sensor above the ground below the robot; range_noise: standard deviation of the range
    error at 0 m, growing by `range_noise_per_m` per metre; dropout: probability that a return
    is lost; min_range, max_range: the returns kept.
    """

    layout: str = "gradient-32"
    azimuth_step_deg: float = 0.25
    mount_height: float = 0.52
    range_noise: float = 0.01
    range_noise_per_m: float = 0.002
    dropout: float = 0.0
    min_range: float = 0.3
    max_range: float = 40.0

    def __post_init__(self) -> None:
        if self.layout not in BEAM_LAYOUTS:
            raise ValueError(f"layout must be one of {sorted(BEAM_LAYOUTS)}, got {self.layout!r}")
        in_interval(self.azimuth_step_deg, "azimuth_step_deg", 0.01, 10.0, False, False)
        positive(self.mount_height, "mount_height")
        non_negative(self.range_noise, "range_noise")
        non_negative(self.range_noise_per_m, "range_noise_per_m")
        in_interval(self.dropout, "dropout", 0.0, 1.0, False, True)
        non_negative(self.min_range, "min_range")
        if positive(self.max_range, "max_range") <= self.min_range:
            raise ValueError("max_range must be > min_range")

    def directions(self) -> NDArray[np.float64]:
        """Unit ray directions in the sensor frame, firing-major: (n_azimuth * n_beams, 3)."""
        elevation = np.radians(np.asarray(BEAM_LAYOUTS[self.layout]))
        count = round(360.0 / self.azimuth_step_deg)
        azimuth = np.arange(count) * (2.0 * math.pi / count)
        az, el = np.meshgrid(azimuth, elevation, indexing="ij")
        return np.stack(
            [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1
        ).reshape(-1, 3)


@dataclass(frozen=True)
class MujocoScan:
    """One sweep: `points` (n, 3) float32 in the body frame (z from the ground below the robot;
    NaN rows are no-returns) and `labels` (n,) the ground truth of each row (-1 ground, -2 no
    return, otherwise the obstacle's index)."""

    points: NDArray[np.float32]
    labels: NDArray[np.int64]


class MujocoLidar:
    """Casts a sensor's rays into a MuJoCo scene.

    `ground_height(x, y)` gives the height of the ground below the robot, which the body frame's
    z is measured from.
    """

    def __init__(
        self, geoms: Sequence[Geom], sensor: Optional[SensorModel] = None, seed: int = 0
    ) -> None:
        import mujoco

        self._mujoco = mujoco
        self.sensor = sensor if sensor is not None else SensorModel()
        if not isinstance(self.sensor, SensorModel):
            raise TypeError(f"sensor must be a SensorModel, got {type(self.sensor).__name__}")
        self.geoms = tuple(geoms)
        self.model, self.labels, self.bodies = build_model(self.geoms)
        self.data = mujoco.MjData(self.model)
        self._directions = self.sensor.directions()
        self._rng = np.random.default_rng(integer_at_least(seed, "seed", 0))
        mujoco.mj_kinematics(self.model, self.data)

    def move(self, index: int, position: Sequence[float]) -> None:
        """Puts the `index`-th mocap geom's body at a world position (x, y, z)."""
        x, y, z = finite_tuple(position, "position", ("x", "y", "z"))
        self.data.mocap_pos[self.model.body_mocapid[self.bodies[index]]] = (x, y, z)

    def scan(self, pose: Sequence[float], ground_height: float) -> MujocoScan:
        """One sweep from the robot at `pose` (x, y, theta) standing on ground of height
        `ground_height` (world z)."""
        mujoco = self._mujoco
        x, y, theta = finite_tuple(pose, "pose", ("x", "y", "theta"))
        mujoco.mj_kinematics(self.model, self.data)
        cfg = self.sensor
        c, s = math.cos(theta), math.sin(theta)
        d = self._directions
        world = np.empty_like(d)
        world[:, 0] = c * d[:, 0] - s * d[:, 1]
        world[:, 1] = s * d[:, 0] + c * d[:, 1]
        world[:, 2] = d[:, 2]
        n = world.shape[0]
        origin = np.array([x, y, ground_height + cfg.mount_height])
        geom = np.zeros(n, dtype=np.int32)
        dist = np.zeros(n)
        mujoco.mj_multiRay(
            self.model,
            self.data,
            origin,
            world.ravel(),
            None,
            1,
            -1,
            geom,
            dist,
            None,
            n,
            cfg.max_range,
        )
        hit = (geom >= 0) & (dist >= cfg.min_range) & (dist <= cfg.max_range)
        sigma = cfg.range_noise + cfg.range_noise_per_m * dist
        noisy = dist + self._rng.normal(0.0, 1.0, n) * sigma
        if cfg.dropout > 0.0:
            hit &= self._rng.random(n) >= cfg.dropout
        points = d * noisy[:, None]
        points[:, 2] += cfg.mount_height
        points[~hit] = np.nan
        labels = np.where(hit, self.labels[np.maximum(geom, 0)], -2)
        return MujocoScan(points.astype(np.float32), labels)
