"""The perception stage: LiDAR cloud + robot pose -> obstacle ellipses in the world frame.

Per frame (paper Sec. III.B(2)-(3), with the changes docs/perception.md explains): crop the cloud
to the local map around the robot; update the local obstacle map (C++ `LocalMap`: highest and
lowest return per cell over a short window of ground, the ground reference of every cell on any
terrain, obstacle cells as steps above it, and the memory of static structure kept until rays
pass through it); cluster the obstacle cells by grid DBSCAN with a reach in metres; cover each
cluster by one or more minimum bounding ellipses, splitting long and non-convex ones and any
that would cover the robot's footprint, at most `max_ellipses` in all.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Any, Dict, Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validation import finite, in_interval, integer_at_least, non_negative, positive
from .clustering import GridDbscan
from .point_cloud import as_cloud, as_pose

#: Grids larger than this a side are refused (900 x 900 is the paper's finest).
MAX_GRID_CELLS = 4096

#: The edges along the rays use the returns up to this far beyond the window's edge (m), the
#: map's cells none of them. With every return of the scan there, the far edge of a curb 6-9 m
#: away, compared with the street 20 m behind it, marked metres of the street in its shadow as
#: obstacles (docs/perception.md).
FREE_SPACE_MARGIN = 1.5

#: The crop keeps returns up to this far beyond the window's edge (m) for the map's free-space
#: evidence: a ray that ends 20 m away passed through every cell on its way. Few rays below the
#: sensor's height cross a cell 6-7.5 m away, and most of them come down beyond
#: FREE_SPACE_MARGIN; without them a walker's trail there is never cleared.
CLEARING_REACH = 22.5

#: The map works in a frame whose origin (the anchor) lies near the robot: its points are float32
#: and its cells int32, exact to a millimetre only within about 10 km of that origin. Farther
#: from the anchor than this, the stage moves the anchor to the robot and starts a new map.
ANCHOR_REACH = 1.0e4

# The window and height band default to the C++ crop box's, the local map's and the ellipse
# cover's fields to their C++ structs, so each is written once (cpp/include/hexguide/
# point_cloud.hpp, local_map.hpp, obstacle_cover.hpp).
_CROP_DEFAULTS = _core.CropBox()
_MAP_DEFAULTS = _core.LocalMapConfig()
_COVER_DEFAULTS = _core.CoverOptions()


@dataclass(frozen=True)
class PerceptionConfig:
    """Parameters of the perception stage (SI units; z is measured from the ground below the
    robot).

    window_size: side of the square local map centred on the robot.
    resolution: cell side; the grid has round(window_size / resolution) cells a side.
    z_min, z_max: band of point heights kept. z_max cuts ceilings but stays above the user's
        head; z_min is low enough that the ground beyond a drop-off (stairs down, a platform
        edge) is still seen.
    sensor_height: the LiDAR's height above the ground below the robot.
    step_height: a cell whose returns span more than this, or whose highest return stands more
        than this above the local ground reference at the edge of the known ground, is an
        obstacle (curbs and steps from 0.10 m; rough ground of +-2 cm is not).
    tall_height: a cell standing more than this above the ground reference is an obstacle
        wherever it is.
    edge_reach: a step counts only within this distance of lower ground or of ground never
        seen: a curb's top and a drop-off's lip do, the middle of a platform does not.
    max_slope: the steepest the ground may slope (m/m); ramps up to it are not obstacles
        (1:12 ramps are 0.083).
    roughness: peak to peak of the ground's roughness (m): a return this much lower than the
        slope allows is still ground, one lower still lies beyond a drop; along the rays, a
        return more than this above what the slope allows (from the ring before it, or above
        the ground reference) is a step up, a drop's lip or a raised top's far edge.
    ground_cell: cell of the ground reference (rounded to a multiple of `resolution`).
    cluster_reach: grid DBSCAN reach in metres, k = max(1, round(cluster_reach / resolution))
        cells, so the same scene gives the same obstacles at every resolution.
    min_pts: grid DBSCAN core count (cells in the (2k+1)^2 block, itself included).
    noise_reach: a cell DBSCAN leaves as noise but that the newest scan shows to be an obstacle
        on its own (returns spanning more than step_height, or higher than tall_height above the
        ground: a bench's leg, a wall's end at a grazing angle) joins the nearest cluster within
        this distance (m), or becomes a cluster of its own (0: such cells are dropped as noise).
    noise_range: such cells are kept only within this distance of the robot (m). Farther out
        the rings are metres apart, a return is wider (beam divergence) and more often a mixed
        one between an object and what stands behind it, and the robot sees the object again,
        nearer, before it matters.
    voxel_size: optional pcl::VoxelGrid leaf applied to the cropped newest scan (None: off).
    n_scans: scans whose ground is remembered, the newest included (1: the newest scan only).
    memory_scans: an obstacle cell seen before stays an obstacle until rays pass through it,
        it leaves the window, or it has not been seen again for this many scans (0: no memory).
    free_scans: a newly seen obstacle cell is remembered only if none of this many earlier
        scans saw through it (it did not move in).
    structure_scans: a remembered cell is static structure (`ellipse_structure`) once this
        many scans have seen it as an obstacle (three at least): a walker's surface can linger
        in a cell it was not seen to move into for a few scans, a wall's stays.
    clear_margin: how far beyond a cell a ray must reach to count as passing through it (m).
    footprint_radius: the robot's own footprint: no obstacle cell within it (grown by half a
        cell diagonal), and no ellipse reaching into it nearer the robot than its own cells by
        more than a cell (such an ellipse is split; one that comes no nearer than the
        obstacle's returns, a post or a person beside the robot, stays whole).
    max_area_ratio: a cluster's piece is split while its ellipse's area exceeds this many times
        the area of the piece's own cells, cells finer than `min_cell` counting as that wide.
    min_cell: see max_area_ratio (m); a shell of returns one cell thick is as thick at 1.7 cm
        cells as at 5 cm, so the rule asks the same of every resolution.
    min_split_length: a cluster whose ellipse is at most this long (2a, m) is not split for
        area (the footprint rule still applies): so short an ellipse cannot take much free
        space, and a pedestrian stays one detection from scan to scan, so the tracker does not
        see its centre jump by half a body width.
    split_structure: flag the ellipses of static structure (`ellipse_structure`), so that the
        guide loop takes them as they stand and tracks only what is new or moving.
    max_ellipses: at most this many ellipses per frame (splitting stops there; beyond it the
        farthest are dropped); every result reports the cap and whether it was reached.
    """

    window_size: float = _CROP_DEFAULTS.size
    resolution: float = _MAP_DEFAULTS.resolution
    z_min: float = _CROP_DEFAULTS.z_min
    z_max: float = _CROP_DEFAULTS.z_max
    sensor_height: float = _MAP_DEFAULTS.sensor_height
    step_height: float = _MAP_DEFAULTS.step_height
    tall_height: float = _MAP_DEFAULTS.tall_height
    edge_reach: float = _MAP_DEFAULTS.edge_reach
    max_slope: float = _MAP_DEFAULTS.max_slope
    roughness: float = _MAP_DEFAULTS.roughness
    ground_cell: float = _MAP_DEFAULTS.ground_cell
    cluster_reach: float = 0.1
    min_pts: int = 3
    noise_reach: float = 0.3
    noise_range: float = 6.0
    voxel_size: Optional[float] = None
    n_scans: int = _MAP_DEFAULTS.ground_scans + 1
    memory_scans: int = _MAP_DEFAULTS.memory_scans
    free_scans: int = _MAP_DEFAULTS.free_scans
    structure_scans: int = _MAP_DEFAULTS.structure_scans
    clear_margin: float = _MAP_DEFAULTS.clear_margin
    footprint_radius: float = _MAP_DEFAULTS.footprint_radius
    max_area_ratio: float = _COVER_DEFAULTS.max_area_ratio
    min_cell: float = _COVER_DEFAULTS.min_cell
    min_split_length: float = _COVER_DEFAULTS.min_split_length
    max_ellipses: int = _COVER_DEFAULTS.max_ellipses
    split_structure: bool = True

    def __post_init__(self) -> None:
        positive(self.window_size, "window_size")
        # a millimetre to ten metres: beyond that the grid's cell count overflows or means nothing
        in_interval(self.resolution, "resolution", 1e-3, 10.0, False, False)
        cells = self.window_size / self.resolution
        if not (math.isfinite(cells) and 3 <= round(cells) <= MAX_GRID_CELLS):
            raise ValueError(
                f"window_size / resolution must give 3..{MAX_GRID_CELLS} cells a side, "
                f"got {cells:.6g}"
            )
        if finite(self.z_min, "z_min") >= finite(self.z_max, "z_max"):
            raise ValueError(f"z_min must be < z_max, got {self.z_min} and {self.z_max}")
        positive(self.sensor_height, "sensor_height")
        positive(self.step_height, "step_height")
        if finite(self.tall_height, "tall_height") < self.step_height:
            raise ValueError(
                f"tall_height must be >= step_height, got {self.tall_height} and {self.step_height}"
            )
        non_negative(self.edge_reach, "edge_reach")
        non_negative(self.max_slope, "max_slope")
        non_negative(self.roughness, "roughness")
        positive(self.ground_cell, "ground_cell")
        positive(self.cluster_reach, "cluster_reach")
        integer_at_least(self.min_pts, "min_pts", 1)
        non_negative(self.noise_reach, "noise_reach")
        non_negative(self.noise_range, "noise_range")
        if self.voxel_size is not None:
            positive(self.voxel_size, "voxel_size")
        integer_at_least(self.n_scans, "n_scans", 1)
        integer_at_least(self.memory_scans, "memory_scans", 0)
        integer_at_least(self.free_scans, "free_scans", 0)
        integer_at_least(self.structure_scans, "structure_scans", 1)
        non_negative(self.clear_margin, "clear_margin")
        non_negative(self.footprint_radius, "footprint_radius")
        positive(self.max_area_ratio, "max_area_ratio")
        non_negative(self.min_cell, "min_cell")
        non_negative(self.min_split_length, "min_split_length")
        integer_at_least(self.max_ellipses, "max_ellipses", 1)
        if not isinstance(self.split_structure, bool):
            raise TypeError(
                f"split_structure must be a bool, got {type(self.split_structure).__name__}"
            )

    @property
    def grid_cells(self) -> int:
        """Cells a side of the (square) grid."""
        return round(self.window_size / self.resolution)

    @property
    def k(self) -> int:
        """The grid DBSCAN reach in cells at this resolution."""
        return max(1, round(self.cluster_reach / self.resolution))

    def map_config(self) -> Any:
        """The C++ local map's parameters (``_core.LocalMapConfig``)."""
        config = _core.LocalMapConfig()
        config.size = float(self.window_size)
        config.resolution = float(self.resolution)
        config.sensor_height = float(self.sensor_height)
        config.step_height = float(self.step_height)
        config.tall_height = float(self.tall_height)
        config.edge_reach = float(self.edge_reach)
        config.max_slope = float(self.max_slope)
        config.roughness = float(self.roughness)
        config.ground_cell = float(self.ground_cell)
        config.ground_scans = int(self.n_scans) - 1
        config.memory_scans = int(self.memory_scans)
        config.free_scans = int(self.free_scans)
        config.structure_scans = int(self.structure_scans)
        config.clear_margin = float(self.clear_margin)
        config.footprint_radius = float(self.footprint_radius)
        config.edge_margin = float(FREE_SPACE_MARGIN)
        config.validate()
        return config


@dataclass(frozen=True)
class PerceptionResult:
    """One frame of the perception stage.

    ellipses: (m, 5) float64 (cx, cy, a, b, theta), world frame; one or more per cluster.
    ellipse_clusters: (m,) int32 the cluster (label) each ellipse covers part of.
    ellipse_cells: (m,) int32 how many cells of that cluster it covers.
    ellipse_structure: (m,) bool whether it covers static structure: a cluster at least half
    of whose cells the local map holds as structure (cells `structure_scans` scans saw as
    obstacles and none saw through) rather than something new or moving (`split_structure`;
    all False without it).
    elevation: (n, n) float32 highest return per cell (NaN = unknown); height: (n, n) float32
    height of that return above the local ground reference (NaN = unknown); binary: (n, n)
    bool obstacle cells; labels: (n, n) int32 (-1 free/noise). The grids are read-only views of
    the stage's buffers, valid until its next `process` call; `copy()` keeps them.
    origin: world (x0, y0) of the grid's outer corner; resolution: cell side.
    n_points: rows of the input cloud; n_non_finite: its NaN/inf rows (no-returns, dropped);
    n_kept: points of the newest scan inside the band and the window grown by
    CLEARING_REACH on every side (those beyond the window only clear the map);
    n_history: remembered ground records of earlier scans binned into this frame.
    n_clusters: grid DBSCAN clusters; max_ellipses: the cap on the ellipses; cap_reached:
    whether it was reached (splitting stopped there); n_dropped: ellipses dropped beyond it
    (the farthest); n_over_ratio: ellipses left above max_area_ratio for want of room (those
    of clusters no longer than min_split_length are exempt).
    map_stats: the local map's counters (remembered cells, cells cleared by rays, new cells
    refused as moving, ...).
    stage_seconds: wall time of each stage.
    """

    ellipses: NDArray[np.float64]
    ellipse_clusters: NDArray[np.int32]
    ellipse_cells: NDArray[np.int32]
    ellipse_structure: NDArray[np.bool_]
    elevation: NDArray[np.float32]
    height: NDArray[np.float32]
    binary: NDArray[np.bool_]
    labels: NDArray[np.int32]
    origin: tuple[float, float]
    resolution: float
    n_points: int
    n_non_finite: int
    n_kept: int
    n_history: int
    n_clusters: int
    max_ellipses: int
    cap_reached: bool
    n_dropped: int
    n_over_ratio: int
    map_stats: Dict[str, float] = field(default_factory=dict)
    stage_seconds: Dict[str, float] = field(default_factory=dict)

    @property
    def n_ellipses(self) -> int:
        return int(self.ellipses.shape[0])

    def copy(self) -> PerceptionResult:
        """A result whose grids no longer share memory with the stage."""
        return replace(
            self,
            elevation=self.elevation.copy(),
            height=self.height.copy(),
            binary=self.binary.copy(),
            labels=self.labels.copy(),
            map_stats=dict(self.map_stats),
            stage_seconds=dict(self.stage_seconds),
        )


STAGES = ("crop", "local_map", "clustering", "ellipses")


def _read_only(array: NDArray[Any]) -> NDArray[Any]:
    view = array.view()
    view.flags.writeable = False
    return view


class Perception:
    """The perception stage; keeps its local map (remembered ground and obstacles) between
    frames."""

    def __init__(self, config: Optional[PerceptionConfig] = None) -> None:
        if config is None:
            config = PerceptionConfig()
        if not isinstance(config, PerceptionConfig):
            raise TypeError(f"config must be a PerceptionConfig, got {type(config).__name__}")
        if config.voxel_size is not None and not _core.with_pcl:
            raise NotImplementedError("voxel_size needs hexguide built with PCL")
        self.config = config
        n = config.grid_cells
        self._map = _core.LocalMap(config.map_config())
        self._labels = np.full((n, n), -1, dtype=np.int32)
        self._crop_buffer = np.empty((0, 3), dtype=np.float32)
        # The cells of `_labels` the last frame labelled (its obstacle cells; None: unknown, the
        # whole grid is rewritten): only they need resetting before the next clustering.
        self._labelled: Optional[NDArray[np.int32]] = None
        self._clusterer = GridDbscan(config.k, config.min_pts)
        self._noise_reach = max(1, round(config.noise_reach / config.resolution))
        self._cover = _core.CoverOptions()
        self._cover.max_area_ratio = float(config.max_area_ratio)
        self._cover.min_cell = float(config.min_cell)
        self._cover.min_split_length = float(config.min_split_length)
        self._cover.max_ellipses = int(config.max_ellipses)
        self._cover.footprint_radius = float(config.footprint_radius)
        self._anchor: Optional[tuple[float, float]] = None
        # The map, the label grid, the crop buffer and the cover's footprint are the stage's
        # own state, rewritten by every frame: calls from several threads take turns.
        self._lock = threading.Lock()

    def _structure_clusters(
        self, obstacle_cells: NDArray[np.int32], n_clusters: int
    ) -> NDArray[np.bool_]:
        """Per cluster, whether at least half its cells are static structure."""
        flat = self._labels.reshape(-1)
        structure = flat[self._map.structure_cells]
        everything = flat[obstacle_cells]
        total = np.bincount(everything[everything >= 0], minlength=n_clusters)
        held = np.bincount(structure[structure >= 0], minlength=total.size)
        return np.asarray(2 * held >= np.maximum(total, 1), dtype=bool)

    def reset(self) -> None:
        """Forget the remembered ground and obstacles (after a relocalisation or a pose jump);
        the next frame sets a new anchor."""
        with self._lock:
            self._map.reset()
            self._anchor = None

    def _local(self, x: float, y: float) -> tuple[float, float]:
        """The anchor of the map's frame for a robot at world (x, y), set on the first frame and
        moved (with a new map) when the robot is more than ANCHOR_REACH from it."""
        anchor = self._anchor
        if anchor is None or max(abs(x - anchor[0]), abs(y - anchor[1])) > ANCHOR_REACH:
            if anchor is not None:
                self._map.reset()
            # The robot's own position, so that the grid's cells, fine and coarse, lie where
            # they would at any other place on Earth for the same walk.
            anchor = (x, y)
            self._anchor = anchor
        return anchor

    def process(self, cloud: Any, pose: Sequence[float]) -> PerceptionResult:
        """One frame: `cloud` (n, 3) float32/float64 in the robot's body frame (x forward, z up,
        z = 0 on the ground; NaN rows are no-returns) and the robot's world `pose` (x, y,
        theta) at the time of the scan -> PerceptionResult.

        Raises TypeError for a non-float cloud, ValueError for a wrong shape, an empty cloud or
        a cloud without a single finite point. A stage shared by threads serves one frame at a
        time; the grids of a result stay valid until the stage's next frame, whoever asks.
        """
        t0 = time.perf_counter()
        points = as_cloud(cloud, "cloud")
        x, y, theta = as_pose(pose, "pose")
        if points.shape[0] == 0:
            raise ValueError("cloud must contain at least one point, got an empty (0, 3) array")
        with self._lock:
            return self._process(points, x, y, theta, t0)

    def _process(
        self, points: NDArray[Any], x: float, y: float, theta: float, t0: float
    ) -> PerceptionResult:
        clock = time.perf_counter
        cfg = self.config
        n_points = int(points.shape[0])
        # Everything below works relative to the anchor, in float64 until the crop; world
        # coordinates come back only in the ellipses' centres and the grid's origin.
        ax, ay = self._local(x, y)
        x, y = x - ax, y - ay
        ox, oy, n = _core.centered_grid(x, y, cfg.window_size, cfg.resolution)
        res = cfg.resolution
        size = n * res
        if self._crop_buffer.shape[0] < n_points:
            self._crop_buffer = np.empty((n_points, 3), dtype=np.float32)
        kept, (_, n_non_finite, _, n_kept) = _core.crop_to_world(
            points,
            (x, y, theta),
            (ox + 0.5 * size, oy + 0.5 * size),
            size + 2.0 * CLEARING_REACH,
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

        stats = self._map.update(kept, x, y)
        binary = self._map.binary
        t2 = clock()
        # Every label the last frame set lies on one of its obstacle cells (DBSCAN labels
        # occupied cells, adopt_noise some of them).
        stale, self._labelled = self._labelled, None
        self._clusterer(binary, self._labels, stale=stale)
        n_clusters = self._clusterer.clusters
        obstacle_cells = self._map.obstacle_cells
        if cfg.noise_reach > 0.0:
            certain = self._map.certain_cells
            if certain.size:
                n_clusters = _core.adopt_noise(
                    self._labels,
                    certain,
                    self._noise_reach,
                    n_clusters,
                    ((x - ox) / res, (y - oy) / res),
                    cfg.noise_range / res,
                )
        self._labelled = obstacle_cells
        t3 = clock()
        cover = self._cover
        cover.footprint_x = x
        cover.footprint_y = y
        ellipses, clusters, cells, info = _core.cover_clusters(
            self._labels, obstacle_cells, ox, oy, res, cover
        )
        if cfg.split_structure and clusters.size:
            structure = self._structure_clusters(obstacle_cells, n_clusters)[clusters]
        else:
            structure = np.zeros(clusters.shape, dtype=bool)
        ellipses[:, 0] += ax
        ellipses[:, 1] += ay
        t4 = clock()

        return PerceptionResult(
            ellipses=ellipses,
            ellipse_clusters=clusters,
            ellipse_cells=cells,
            ellipse_structure=structure,
            elevation=self._map.elevation,
            height=self._map.height,
            binary=binary,
            labels=_read_only(self._labels),
            origin=(float(ax + ox), float(ay + oy)),
            resolution=res,
            n_points=n_points,
            n_non_finite=int(n_non_finite),
            n_kept=int(n_kept),
            n_history=int(stats["ground_records"]),
            n_clusters=int(n_clusters),
            max_ellipses=int(cfg.max_ellipses),
            cap_reached=bool(info["cap_reached"]),
            n_dropped=int(info["dropped"]),
            n_over_ratio=int(info["over_ratio"]),
            map_stats=dict(stats),
            stage_seconds=dict(zip(STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3))),
        )
