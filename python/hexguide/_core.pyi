# Type stubs of the private C++ extension; the public API is the hexguide package.
import numpy as np
from numpy.typing import NDArray

with_pcl: bool

# grid_dbscan.cpp
def grid_dbscan(
    occupancy: NDArray[np.bool_] | NDArray[np.uint8],
    k: int = 1,
    min_pts: int = 3,
    out: NDArray[np.int32] | None = None,
    core: NDArray[np.bool_] | None = None,
) -> NDArray[np.int32]: ...

class GridDbscan:
    def __init__(self, k: int = 1, min_pts: int = 3) -> None: ...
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

# perception.cpp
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
