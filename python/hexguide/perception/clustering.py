"""Grid DBSCAN of an occupancy grid (the paper's k-order eight-connected DBSCAN, Algorithm 1).

The neighbourhood of an occupied cell is the set of occupied cells in the (2k+1) x (2k+1) block
centred on it, itself included; a cell is core when that count is >= `min_pts`. This is DBSCAN
with the Chebyshev metric on cell indices and eps = k: core and noise cells are exactly those of
``sklearn.cluster.DBSCAN(metric="chebyshev", eps=k, min_samples=min_pts)`` on the occupied cells'
indices. A border cell joins the lowest-numbered cluster that has a core cell within reach, which
is the cluster scikit-learn gives it when the cells are listed in row-major order; clusters are
numbered 0..n-1 in raster order of their first core cell.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validation import as_numeric_array, integer_at_least

# Reaches beyond any grid's side behave alike; the cap keeps the value a C int.
_MAX_PARAMETER = 2**31 - 1


def _occupancy(value: Any, name: str = "occupancy") -> NDArray[Any]:
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be a 2-D array of bool or uint8, got {type(value).__name__}")
    grid = value if isinstance(value, np.ndarray) else as_numeric_array(value, name)
    if grid.dtype != np.bool_ and grid.dtype != np.uint8:
        raise TypeError(f"{name} must have dtype bool or uint8, got {grid.dtype}")
    if grid.ndim != 2:
        raise ValueError(f"{name} must be a 2-D grid (rows, cols), got shape {grid.shape}")
    return grid


def _parameters(k: Any, min_pts: Any) -> tuple[int, int]:
    k = min(integer_at_least(k, "k", 1), _MAX_PARAMETER)
    min_pts = min(integer_at_least(min_pts, "min_pts", 1), _MAX_PARAMETER)
    return k, min_pts


def grid_dbscan(
    occupancy: Any, k: int = 1, min_pts: int = 3, return_core: bool = False
) -> NDArray[np.int32] | tuple[NDArray[np.int32], NDArray[np.bool_]]:
    """Cluster the occupied cells of a grid.

    Parameters
    ----------
    occupancy : ndarray, shape (rows, cols), bool or uint8
        Non-zero cells are occupied.
    k : int >= 1
        Reach in cells; eps = k * resolution in world units.
    min_pts : int >= 1
        Minimum number of occupied cells in a cell's (2k+1) x (2k+1) block (itself included)
        for it to be a core cell.
    return_core : bool
        Also return the core-cell mask.

    Returns
    -------
    labels : ndarray, shape (rows, cols), int32
        -1 for free and noise cells, 0..n-1 for the clusters.
    core : ndarray, shape (rows, cols), bool
        Only with `return_core`: True for core cells.
    """
    grid = _occupancy(occupancy)
    k, min_pts = _parameters(k, min_pts)
    if not return_core:
        return _core.grid_dbscan(grid, k, min_pts)
    core = np.empty(grid.shape, dtype=bool)
    return _core.grid_dbscan(grid, k, min_pts, None, core), core


class GridDbscan:
    """Grid DBSCAN that keeps its workspace between calls (the perception loop's hot path).

    Calls are serialised by an internal lock, so one object may be shared between threads;
    use one per thread for parallel clustering.
    """

    def __init__(self, k: int = 1, min_pts: int = 3) -> None:
        k, min_pts = _parameters(k, min_pts)
        self._impl = _core.GridDbscan(k, min_pts)

    @property
    def k(self) -> int:
        return int(self._impl.k)

    @property
    def min_pts(self) -> int:
        return int(self._impl.min_pts)

    @property
    def clusters(self) -> int:
        """Clusters found by the last call (labels 0..clusters-1)."""
        return int(self._impl.clusters)

    def __call__(
        self,
        occupancy: Any,
        out: NDArray[np.int32] | None = None,
        core: NDArray[np.bool_] | None = None,
        stale: NDArray[np.int32] | None = None,
    ) -> NDArray[np.int32]:
        """Labels (rows, cols) int32 of `occupancy` (rows, cols) bool/uint8; written into `out`
        (int32, same shape, C-contiguous) when given, and the core-cell mask into `core` (bool,
        same shape, C-contiguous) when given. See `grid_dbscan`.

        `stale` (int32 flat indices, with `out`): `out` holds -1 everywhere but at these cells
        (those an earlier labelling set), so only they and the occupied cells are written
        instead of the whole grid."""
        grid = _occupancy(occupancy)
        return self._impl(grid, out, core, stale)

    def __repr__(self) -> str:
        return f"GridDbscan(k={self.k}, min_pts={self.min_pts})"
