# Type stubs of the private C++ extension; the public API is the hexguide package.
# Defaults are written in the C++ code only (`= ...` here), never repeated in these stubs.
from typing import Any, List, Tuple

import numpy as np
from numpy.typing import NDArray

with_pcl: bool

class RlsEstimator:
    def __init__(
        self,
        dim: int,
        forgetting: float,
        weight: NDArray[np.float64] | None = None,
        initial: NDArray[np.float64] | None = None,
        initial_covariance: NDArray[np.float64] | None = None,
    ) -> None: ...
    def update(self, H: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def reset(self) -> None: ...
    @property
    def dim(self) -> int: ...
    @property
    def forgetting(self) -> float: ...
    @property
    def estimate(self) -> NDArray[np.float64]: ...
    @property
    def covariance(self) -> NDArray[np.float64]: ...
    @property
    def accepted(self) -> int: ...
    @property
    def rejected(self) -> int: ...
    @property
    def rejected_nonfinite(self) -> int: ...
    @property
    def rejected_numerical(self) -> int: ...
    @property
    def covariance_repairs(self) -> int: ...

# --- tracking (bindings/tracking.cpp) -------------------------------------------------------
class MotionModel:
    STATIC: MotionModel
    CONSTANT_VELOCITY: MotionModel
    CONSTANT_ACCELERATION: MotionModel
    def __init__(self, value: int) -> None: ...
    def __int__(self) -> int: ...
    @property
    def value(self) -> int: ...

class ObstacleFilterConfig:
    sigma_position: float
    sigma_axis: float
    sigma_theta: float
    q_static: float
    q_velocity: float
    q_jerk: float
    q_axis: float
    q_theta: float
    sigma_velocity0: float
    sigma_acceleration0: float
    initial_probability: List[float]
    leave_rate: List[float]
    single_model: int
    min_axis: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class TrackLifecycleConfig:
    confirm_hits: int
    tentative_timeout: float
    coast_timeout: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

def obstacle_transition(dt: float) -> NDArray[np.float64]: ...
def obstacle_process_noise(
    model: MotionModel, dt: float, config: ObstacleFilterConfig
) -> NDArray[np.float64]: ...
def theta_variance(a: float, b: float, config: ObstacleFilterConfig) -> float: ...
def normalize_ellipse(ellipse: NDArray[np.float64]) -> NDArray[np.float64]: ...
def align_ellipse(
    ellipse: NDArray[np.float64],
    a_ref: float,
    b_ref: float,
    theta_ref: float,
    config: ObstacleFilterConfig,
) -> NDArray[np.float64]: ...

class ObstacleFilter:
    def __init__(self, config: ObstacleFilterConfig, measurement: NDArray[np.float64]) -> None: ...
    def predict(self, dt: float) -> None: ...
    def update(self, measurement: NDArray[np.float64]) -> None: ...
    @property
    def state(self) -> NDArray[np.float64]: ...
    @property
    def covariance(self) -> NDArray[np.float64]: ...
    @property
    def probabilities(self) -> List[float]: ...
    def model_state(self, model: MotionModel) -> NDArray[np.float64]: ...
    def model_covariance(self, model: MotionModel) -> NDArray[np.float64]: ...
    @property
    def ellipse(self) -> NDArray[np.float64]: ...
    @property
    def centre_sigma(self) -> float: ...
    def predict_horizon(
        self, steps: int, dt: float, inflate_sigmas: float = ..., growth_sigmas: float = ...
    ) -> NDArray[np.float64]: ...

class ObstacleTrackSet:
    def __init__(self, filter: ObstacleFilterConfig, lifecycle: TrackLifecycleConfig) -> None: ...
    def advance(self, t: float) -> None: ...
    def apply(
        self,
        track_rows: NDArray[np.int64],
        det_rows: NDArray[np.int64],
        detections: NDArray[np.float64],
    ) -> None: ...
    def gated_distances(
        self, detections: NDArray[np.float64], d_max: float, gate_sigmas: float, outside: float
    ) -> NDArray[np.float64]: ...
    def clear(self) -> None: ...
    def erase(self, rows: NDArray[np.int64] | list[int]) -> None: ...
    @property
    def size(self) -> int: ...
    @property
    def has_time(self) -> bool: ...
    @property
    def time(self) -> float: ...
    @property
    def next_id(self) -> int: ...
    def statuses(self) -> NDArray[np.int8]: ...
    def tracks(
        self,
    ) -> Tuple[
        NDArray[np.int64],
        NDArray[np.int8],
        NDArray[np.int32],
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
    ]: ...
    def predict(
        self,
        steps: int,
        dt: float,
        inflate_sigmas: float,
        include_tentative: bool,
        growth_sigmas: float,
    ) -> Tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], NDArray[np.int8]]: ...

def mpc_cbf(
    states: NDArray[np.float64],
    ellipses: NDArray[np.float64],
    d_safe: float,
    user: bool,
    s: float,
    cane_angle: float,
    length: float = ...,
    headings: NDArray[np.float64] | None = ...,
    barrier: str = ...,
) -> Tuple[NDArray[np.float64], NDArray[np.float64]]: ...

# detour.cpp
def detour_blocked_cells(
    x: float,
    y: float,
    heading: float,
    spacing: float,
    n: int,
    ellipses: NDArray[np.float64],
    limit: float,
) -> NDArray[np.bool_]: ...

# grid_dbscan.cpp
def grid_dbscan(
    occupancy: NDArray[np.bool_] | NDArray[np.uint8],
    k: int = ...,
    min_pts: int = ...,
    out: NDArray[np.int32] | None = None,
    core: NDArray[np.bool_] | None = None,
) -> NDArray[np.int32]: ...

class GridDbscan:
    def __init__(self, k: int = ..., min_pts: int = ...) -> None: ...
    @property
    def k(self) -> int: ...
    @property
    def min_pts(self) -> int: ...
    def __call__(
        self,
        occupancy: NDArray[np.bool_] | NDArray[np.uint8],
        out: NDArray[np.int32] | None = None,
        core: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.int32]: ...

# bounding_ellipse.cpp
def min_bounding_ellipse(
    points: NDArray[np.float64],
) -> tuple[float, float, float, float, float]: ...
def cluster_ellipses(
    labels: NDArray[np.int32], x0: float, y0: float, resolution: float
) -> NDArray[np.float64]: ...

# bounding_ellipse.cpp: several ellipses per cluster
class CoverOptions:
    max_area_ratio: float
    min_cell: float
    min_split_length: float
    max_ellipses: int
    footprint_x: float
    footprint_y: float
    footprint_radius: float
    def __init__(self) -> None: ...

def cover_clusters(
    labels: NDArray[np.int32],
    cells: NDArray[np.int32],
    x0: float,
    y0: float,
    resolution: float,
    options: CoverOptions,
) -> tuple[NDArray[np.float64], NDArray[np.int32], NDArray[np.int32], dict[str, Any]]: ...

# local_map.cpp
class LocalMapConfig:
    size: float
    resolution: float
    sensor_height: float
    step_height: float
    tall_height: float
    edge_reach: float
    max_slope: float
    roughness: float
    ground_cell: float
    ground_scans: int
    memory_scans: int
    free_scans: int
    structure_scans: int
    clear_margin: float
    footprint_radius: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

class LocalMap:
    def __init__(self, config: LocalMapConfig) -> None: ...
    def update(
        self, points: NDArray[np.float32], robot_x: float, robot_y: float
    ) -> dict[str, Any]: ...
    def reset(self) -> None: ...
    @property
    def origin(self) -> tuple[float, float]: ...
    @property
    def cells(self) -> int: ...
    @property
    def elevation(self) -> NDArray[np.float32]: ...
    @property
    def height(self) -> NDArray[np.float32]: ...
    @property
    def binary(self) -> NDArray[np.bool_]: ...
    @property
    def obstacle_cells(self) -> NDArray[np.int32]: ...
    @property
    def certain_cells(self) -> NDArray[np.int32]: ...
    @property
    def structure_cells(self) -> NDArray[np.int32]: ...

# perception.cpp
class CropBox:
    center_x: float
    center_y: float
    size: float
    z_min: float
    z_max: float
    def __init__(self) -> None: ...
    def validate(self) -> None: ...

def crop_to_world(
    points: NDArray[np.float32] | NDArray[np.float64],
    pose: tuple[float, float, float],
    center: tuple[float, float],
    size: float,
    z_min: float,
    z_max: float,
    out: NDArray[np.float32] | None = None,
) -> tuple[NDArray[np.float32], tuple[int, int, int, int]]: ...
def accumulate_max(
    points: NDArray[np.float32] | NDArray[np.float64],
    origin: tuple[float, float],
    resolution: float,
    grid: NDArray[np.float32],
    z_accept: float = ...,
) -> int: ...
def elevation_grid(
    points: NDArray[np.float32] | NDArray[np.float64],
    origin: tuple[float, float],
    resolution: float,
    shape: tuple[int, int],
) -> NDArray[np.float32]: ...
def sobel_gradient(
    elevation: NDArray[np.float32], resolution: float, out: NDArray[np.float32] | None = None
) -> NDArray[np.float32]: ...
def binarize(
    elevation: NDArray[np.float32],
    gradient: NDArray[np.float32],
    q_th: float,
    s_th: float,
    out: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]: ...
def gradient_and_binarize(
    elevation: NDArray[np.float32],
    resolution: float,
    q_th: float,
    s_th: float,
    gradient: NDArray[np.float32],
    binary: NDArray[np.bool_],
) -> int: ...
def centered_grid(
    center_x: float, center_y: float, size: float, resolution: float
) -> tuple[float, float, int]: ...
def compact_ground(
    points: NDArray[np.float32],
    origin: tuple[float, float],
    resolution: float,
    shape: tuple[int, int],
    z_max: float,
) -> NDArray[np.float32]: ...
def voxel_downsample(
    points: NDArray[np.float32] | NDArray[np.float64], leaf_size: float
) -> NDArray[np.float32]: ...
def mpc_cbf_rows(
    states: NDArray[np.float64],
    ellipses: NDArray[np.float64],
    d_safe: float,
    user: bool,
    s: float,
    cane_angle: float,
    beta: float,
    margin: float,
    infinity: float,
    slots: int,
    next: NDArray[np.float64],
    prev: NDArray[np.float64],
    lower: NDArray[np.float64],
    length: float = ...,
    headings: NDArray[np.float64] | None = ...,
    barrier: str = ...,
    heading_variable: bool = ...,
) -> None: ...
def mpc_trailer_rows(
    states: NDArray[np.float64],
    headings: NDArray[np.float64],
    hinge_offset: float,
    cane_length: float,
    next: NDArray[np.float64],
    prev: NDArray[np.float64],
    rhs: NDArray[np.float64],
) -> None: ...
def mpc_rollout(
    state: NDArray[np.float64], inputs: NDArray[np.float64], dt: float
) -> NDArray[np.float64]: ...
def mpc_evaluate(
    state: NDArray[np.float64],
    inputs: NDArray[np.float64],
    dt: float,
    ellipses: NDArray[np.float64],
    agents: int,
    d_safe_robot: float,
    d_safe_user: float,
    s: float,
    cane_angle: float,
    beta: float,
    weights: NDArray[np.float64],
    mu_pow: NDArray[np.float64],
    v_tgt: NDArray[np.float64],
    reference: NDArray[np.float64],
    u_prev: NDArray[np.float64],
    bounds: NDArray[np.float64] | None = None,
    step: NDArray[np.float64] | None = None,
    kappa_robot: float = ...,
    kappa_user: float = ...,
    trailer: bool = ...,
    hinge_offset: float = ...,
    cane_length: float = ...,
    cane_bound: float = ...,
    barrier: str = ...,
) -> Tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    float,
    Tuple[float, float, float, float],
    NDArray[np.float64],
]: ...
def mpc_user_headings(
    states: NDArray[np.float64], psi0: float, hinge_offset: float, cane_length: float
) -> NDArray[np.float64]: ...
