"""Minimum bounding ellipses (MBEs) of point sets and of grid clusters.

An ellipse is ``(cx, cy, a, b, theta)``: centre, semi-axes ``a >= b > 0`` and the angle of the
a-axis from +x in ``(-pi/2, pi/2]``. The control barrier functions trust an obstacle's ellipse to
contain it, so these contain every input point (for clusters: all four corners of every cell),
with an area within ~1e-9 (relative) of the minimum.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._validation import as_numeric_array, finite_tuple, positive, real_array


def min_bounding_ellipse(points: Any) -> tuple[float, float, float, float, float]:
    """Minimum-area ellipse containing every point.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Finite (x, y) coordinates, not all on one line (their minimum ellipse would be a
        segment, with b = 0).

    Returns
    -------
    tuple of float
        (cx, cy, a, b, theta).
    """
    xy = real_array(points, "points", shape=(None, 2), allow_nonfinite=False)
    if xy.shape[0] == 0:
        raise ValueError("points must hold at least one point, got shape (0, 2)")
    cx, cy, a, b, theta = _core.min_bounding_ellipse(xy)
    return (float(cx), float(cy), float(a), float(b), float(theta))


def cluster_ellipses(labels: Any, origin: Any, resolution: float) -> NDArray[np.float64]:
    """One minimum-area ellipse per cluster of a label grid, in world coordinates.

    Parameters
    ----------
    labels : ndarray, shape (rows, cols), integer
        As returned by `grid_dbscan`: -1 for free/noise cells, clusters numbered 0..n-1.
    origin : (x0, y0)
        World coordinates of the grid's lower-left corner: cell [iy, ix] spans
        [x0 + ix * res, x0 + (ix + 1) * res] x [y0 + iy * res, y0 + (iy + 1) * res].
    resolution : float > 0
        Cell size in metres.

    Returns
    -------
    ndarray, shape (n, 5), float64
        Row j is the ellipse (cx, cy, a, b, theta) of cluster j, enclosing all four corners of
        each of its cells.
    """
    if isinstance(labels, (str, bytes)) or labels is None:
        raise TypeError(f"labels must be a 2-D integer array, got {type(labels).__name__}")
    grid = labels if isinstance(labels, np.ndarray) else as_numeric_array(labels, "labels")
    if grid.dtype.kind not in "iu":
        raise TypeError(f"labels must have an integer dtype, got {grid.dtype}")
    if grid.ndim != 2:
        raise ValueError(f"labels must be a 2-D grid (rows, cols), got shape {grid.shape}")
    if grid.dtype != np.int32:
        if grid.size and (grid.min() < -1 or grid.max() > np.iinfo(np.int32).max):
            raise ValueError("labels must be -1 or cluster numbers 0..n-1 that fit in int32")
        grid = grid.astype(np.int32)
    x0, y0 = finite_tuple(origin, "origin", ("x0", "y0"))
    res = positive(resolution, "resolution")
    return _core.cluster_ellipses(grid, x0, y0, res)
