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
