"""Elevation grid, Sobel slope and binarisation (the paper's Q, S and G of eq. 24).

Grids are row-major [iy, ix] with cell centres at (x0 + (ix + 0.5) res, y0 + (iy + 0.5) res).
The elevation of a cell is the highest z of the points in it, NaN where none fell: unknown,
which is never read as ground and never as an obstacle. The slope is the Sobel gradient
magnitude in metres per metre, hypot(sobel_x, sobel_y) / (8 res); a 3x3 stencil touching an
unknown cell gives NaN (no evidence). Binarisation: (q > q_th) OR (s > s_th), False where q is
unknown. See docs/perception.md.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validation import as_numeric_array, finite, finite_tuple, grid_shape, positive
from .point_cloud import as_cloud


def as_origin(origin: Any, name: str = "origin") -> tuple[float, float]:
    """A finite (x0, y0) pair."""
    x0, y0 = finite_tuple(origin, name, ("x0", "y0"))
    return x0, y0


def as_grid(grid: Any, name: str) -> NDArray[np.float32]:
    """A 2-D float32 grid (NaN allowed, inf not)."""
    if isinstance(grid, (str, bytes)) or grid is None:
        raise TypeError(f"{name} must be a 2-D float array, got {type(grid).__name__}")
    array = as_numeric_array(grid, name)
    if array.dtype == object or array.dtype.kind not in "fiu":
        raise TypeError(f"{name} must hold real numbers, got dtype {array.dtype}")
    if array.ndim != 2:
        raise ValueError(f"{name} must be a 2-D grid (ny, nx), got shape {array.shape}")
    array = np.ascontiguousarray(array, dtype=np.float32)
    if np.isinf(array).any():
        raise ValueError(f"{name} must not contain inf (NaN marks unknown cells)")
    return array


def elevation_grid(
    points: Any, origin: Sequence[float], resolution: float, shape: Sequence[int]
) -> NDArray[np.float32]:
    """The (ny, nx) float32 grid of the highest z per cell of world-frame `points` (n, 3).

    A point lands in (iy, ix) = (floor((y - y0) / res), floor((x - x0) / res)); points outside
    the grid and NaN/inf rows are skipped; cells without points are NaN.
    """
    cloud = as_cloud(points, "points")
    x0, y0 = as_origin(origin)
    res = positive(resolution, "resolution")
    return _core.elevation_grid(cloud, (x0, y0), res, grid_shape(shape))


def sobel_gradient(elevation: Any, resolution: float) -> NDArray[np.float32]:
    """Slope magnitude (m/m) of an elevation grid: equals
    np.hypot(scipy.ndimage.sobel(q, 0), scipy.ndimage.sobel(q, 1)) / (8 * resolution) where the
    3x3 stencil has no NaN, and is NaN where it has one."""
    q = as_grid(elevation, "elevation")
    return _core.sobel_gradient(q, positive(resolution, "resolution"))


def binarize(elevation: Any, gradient: Any, q_th: float, s_th: float) -> NDArray[np.bool_]:
    """Eq. 24 with OR: (elevation > q_th) | (gradient > s_th), False where elevation is NaN."""
    q = as_grid(elevation, "elevation")
    s = as_grid(gradient, "gradient")
    if s.shape != q.shape:
        raise ValueError(f"gradient must have the shape of elevation {q.shape}, got {s.shape}")
    return _core.binarize(q, s, finite(q_th, "q_th"), finite(s_th, "s_th"))
