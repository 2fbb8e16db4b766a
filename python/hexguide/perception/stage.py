"""The perception stage: LiDAR cloud + robot pose -> obstacle ellipses in the world frame.

Per frame (paper Sec. III.B(2)-(3)): crop the cloud to the local map around the robot, build
the elevation grid (highest z per cell), its Sobel slope, the binary obstacle grid of eq. 24,
grid DBSCAN clusters and one minimum bounding ellipse per cluster.

A single 32-line scan is sparse, so the elevation grid is built from a short sliding window of
pose-compensated scans, but the older scans only contribute ground: their points at or below
`history_max_height`. Obstacles (by height) therefore come from the newest scan alone and a
moving obstacle never smears, while the remembered ground makes unknown cells rarer and gives the
gradient stencil known neighbours. See docs/perception.md.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validation import finite, integer_at_least, non_negative, positive, real
from .clustering import GridDbscan
from .point_cloud import as_cloud, as_pose

#: Grids larger than this a side are refused (900 x 900 is the paper's finest).
MAX_GRID_CELLS = 4096

# The window and height band default to the C++ crop box's, so each is written once
# (cpp/include/hexguide/point_cloud.hpp).
_CROP_DEFAULTS = _core.CropBox()


@dataclass(frozen=True)
class PerceptionConfig:
    """Parameters of the perception stage (SI units; heights are world z, ground at 0).

    window_size: side of the square local map centred on the robot.
    resolution: cell side; the grid has round(window_size / resolution) cells a side.
    z_min, z_max: band of point heights kept. z_max cuts ceilings but stays above the user's
        head; z_min is low enough that the floor beyond a drop-off (stairs down, a platform
        edge) is still seen, so the slope at its edge can mark it.
    q_th: height threshold of eq. 24: a cell higher than this is an obstacle.
    s_th: slope threshold of eq. 24 (m/m): a cell whose Sobel slope exceeds it is an obstacle.
    k, min_pts: grid DBSCAN neighbourhood reach (cells) and core count.
    voxel_size: optional pcl::VoxelGrid leaf applied to the cropped newest scan (None: off).
    n_scans: scans in the sliding window (1: the newest scan only).
    history_max_height: older scans contribute only their points with z <= this (ground).
        math.inf keeps whole scans, which densifies everything but smears moving obstacles.
    """

    window_size: float = _CROP_DEFAULTS.size
    resolution: float = 0.05
    z_min: float = _CROP_DEFAULTS.z_min
    z_max: float = _CROP_DEFAULTS.z_max
    q_th: float = 0.15
    s_th: float = 1.0
    k: int = 1
    min_pts: int = 3
    voxel_size: float | None = None
    n_scans: int = 5
    history_max_height: float = 0.05

    def __post_init__(self) -> None:
        positive(self.window_size, "window_size")
        positive(self.resolution, "resolution")
        cells = self.window_size / self.resolution
        if not 3 <= round(cells) <= MAX_GRID_CELLS:
            raise ValueError(
                f"window_size / resolution must give 3..{MAX_GRID_CELLS} cells a side, "
                f"got {cells:.6g}"
            )
        if finite(self.z_min, "z_min") >= finite(self.z_max, "z_max"):
            raise ValueError(f"z_min must be < z_max, got {self.z_min} and {self.z_max}")
        finite(self.q_th, "q_th")
        non_negative(self.s_th, "s_th")
        integer_at_least(self.k, "k", 1)
        integer_at_least(self.min_pts, "min_pts", 1)
        if self.voxel_size is not None:
            positive(self.voxel_size, "voxel_size")
        integer_at_least(self.n_scans, "n_scans", 1)
        real(self.history_max_height, "history_max_height")

    @property
    def grid_cells(self) -> int:
        """Cells a side of the (square) grid."""
        return round(self.window_size / self.resolution)


@dataclass(frozen=True)
class PerceptionResult:
    """One frame of the perception stage.

    ellipses: (m, 5) float64 (cx, cy, a, b, theta), world frame, one per cluster.
    elevation, gradient: (n, n) float32 grids (NaN = unknown); binary: (n, n) bool; labels:
    (n, n) int32 (-1 free/noise). The grids are read-only views of the stage's buffers, valid
    until its next `process` call; `copy()` keeps them.
    origin: world (x0, y0) of the grid's outer corner; resolution: cell side.
    n_points: rows of the input cloud; n_non_finite: its NaN/inf rows (no-returns, dropped);
    n_kept: points of the newest scan inside the window and band; n_history: remembered ground
    records (one per run of returns in a cell) of older scans binned into this frame.
    stage_seconds: wall time of each stage.
    """

    ellipses: NDArray[np.float64]
    elevation: NDArray[np.float32]
    gradient: NDArray[np.float32]
    binary: NDArray[np.bool_]
    labels: NDArray[np.int32]
    origin: tuple[float, float]
    resolution: float
    n_points: int
    n_non_finite: int
    n_kept: int
    n_history: int
    stage_seconds: dict[str, float] = field(default_factory=dict)

    @property
    def n_clusters(self) -> int:
        return int(self.ellipses.shape[0])

    def copy(self) -> PerceptionResult:
        """A result whose grids no longer share memory with the stage."""
        return replace(
            self,
            elevation=self.elevation.copy(),
            gradient=self.gradient.copy(),
            binary=self.binary.copy(),
            labels=self.labels.copy(),
            stage_seconds=dict(self.stage_seconds),
        )


STAGES = ("crop", "elevation", "gradient_binary", "clustering", "ellipses")


def _read_only(array: NDArray[Any]) -> NDArray[Any]:
    view = array.view()
    view.flags.writeable = False
    return view


class Perception:
    """The perception stage; keeps its grids and the sliding window of ground between frames."""

    def __init__(self, config: PerceptionConfig | None = None) -> None:
        if config is None:
            config = PerceptionConfig()
        if not isinstance(config, PerceptionConfig):
            raise TypeError(f"config must be a PerceptionConfig, got {type(config).__name__}")
        if config.voxel_size is not None and not _core.with_pcl:
            raise NotImplementedError("voxel_size needs hexguide built with PCL")
        self.config = config
        n = config.grid_cells
        self._elevation = np.full((n, n), np.nan, dtype=np.float32)
        self._gradient = np.full((n, n), np.nan, dtype=np.float32)
        self._binary = np.zeros((n, n), dtype=bool)
        self._labels = np.full((n, n), -1, dtype=np.int32)
        self._crop_buffer = np.empty((0, 3), dtype=np.float32)
        self._history: deque[NDArray[np.float32]] = deque(maxlen=max(config.n_scans - 1, 0))
        self._clusterer = GridDbscan(config.k, config.min_pts)

    def reset(self) -> None:
        """Forget the sliding window (after a relocalisation or a pose jump)."""
        self._history.clear()

    def process(self, cloud: Any, pose: Sequence[float]) -> PerceptionResult:
        """One frame: `cloud` (n, 3) float32/float64 in the robot's body frame (x forward, z up,
        z = 0 on the ground; NaN rows are no-returns) and the robot's world `pose` (x, y,
        theta) at the time of the scan -> PerceptionResult.

        Raises TypeError for a non-float cloud, ValueError for a wrong shape, an empty cloud or
        a cloud without a single finite point.
        """
        clock = time.perf_counter
        t0 = clock()
        cfg = self.config
        points = as_cloud(cloud, "cloud")
        x, y, theta = as_pose(pose, "pose")
        n_points = int(points.shape[0])
        if n_points == 0:
            raise ValueError("cloud must contain at least one point, got an empty (0, 3) array")
        ox, oy, n = _core.centered_grid(x, y, cfg.window_size, cfg.resolution)
        res = cfg.resolution
        size = n * res
        if self._crop_buffer.shape[0] < n_points:
            self._crop_buffer = np.empty((n_points, 3), dtype=np.float32)
        kept, (_, n_non_finite, _, n_kept) = _core.crop_to_world(
            points,
            (x, y, theta),
            (ox + 0.5 * size, oy + 0.5 * size),
            size,
            cfg.z_min,
            cfg.z_max,
            self._crop_buffer[:n_points],
        )
        if n_non_finite == n_points:
            raise ValueError(
                f"cloud has no finite point: all {n_points} rows are NaN/inf (no returns)"
            )
        if cfg.voxel_size is not None and n_kept > 0:
            kept = _core.voxel_downsample(kept, cfg.voxel_size)
        t1 = clock()

        elevation = self._elevation
        elevation.fill(np.nan)
        _core.accumulate_max(kept, (ox, oy), res, elevation)
        n_history = 0
        for ground in self._history:
            n_history += _core.accumulate_max(
                ground, (ox, oy), res, elevation, cfg.history_max_height
            )
        if cfg.n_scans > 1:
            # The newest scan's ground, already in the world frame, one record per run of
            # points in a cell (the same maxima from far fewer points on coarse grids). An
            # empty scan is remembered too, so the window always spans n_scans scans.
            self._history.append(
                _core.compact_ground(kept, (ox, oy), res, (n, n), cfg.history_max_height)
            )
        t2 = clock()

        _core.gradient_and_binarize(
            elevation, res, cfg.q_th, cfg.s_th, self._gradient, self._binary
        )
        t3 = clock()
        self._clusterer(self._binary, self._labels)
        t4 = clock()
        ellipses = _core.cluster_ellipses(self._labels, ox, oy, res)
        t5 = clock()

        return PerceptionResult(
            ellipses=ellipses,
            elevation=_read_only(elevation),
            gradient=_read_only(self._gradient),
            binary=_read_only(self._binary),
            labels=_read_only(self._labels),
            origin=(float(ox), float(oy)),
            resolution=res,
            n_points=n_points,
            n_non_finite=int(n_non_finite),
            n_kept=int(n_kept),
            n_history=int(n_history),
            stage_seconds=dict(zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4))),
        )
