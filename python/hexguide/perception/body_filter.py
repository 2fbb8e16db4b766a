"""The user and the cane are in the LiDAR's view: their returns are removed before the grid is
built, so that the person the robot guides never becomes an obstacle to avoid.

Geometry, in the robot's body frame (x forward, y left, z up, origin on the ground below the
robot's centre): the cane pivots at its hinge on the robot's rear, `p_hinge = (-hinge_offset, 0)`,
and the user stands at its far end, `p_user = p_hinge - cane_length (cos phi, sin phi)` with the
cane angle phi (0 when the cane trails straight behind). Two volumes are masked:

- the user: an upright cylinder of `user_radius + margin` around `p_user`, up to `user_height`;
- the cane: the points within `cane_radius + margin` of the segment hinge-user in the plane, up
  to `cane_height`.

When phi is not measured the nominal straight cane is used. The mask is tight on purpose: an
obstacle next to the user (a post 0.3 m beside them) must still be seen, so the margin covers the
sensor's range noise and the user's sway, not their surroundings. See docs/controller.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from .._validation import finite, non_negative, positive
from .point_cloud import as_cloud

__all__ = ["BodyFilter", "BodyFilterConfig", "BodyFilterResult"]


@dataclass(frozen=True)
class BodyFilterConfig:
    """The user's and the cane's volumes as the LiDAR sees them (m).

    hinge_offset : distance from the robot's centre back to the cane's hinge.
    cane_length : from the hinge to the user's centre.
    user_radius : radius of the user's footprint (shoulders and swinging arms).
    user_height : the user's height; returns above it are kept.
    cane_radius : half the cane's width (the rigid handle).
    cane_height : top of the cane (the handle's height at the user's end).
    margin : grown on every side of both volumes: range noise and the user's sway.
    """

    hinge_offset: float = 0.3
    cane_length: float = 0.6
    user_radius: float = 0.3
    user_height: float = 2.0
    cane_radius: float = 0.03
    cane_height: float = 1.2
    margin: float = 0.08

    def __post_init__(self) -> None:
        non_negative(self.hinge_offset, "hinge_offset")
        positive(self.cane_length, "cane_length")
        positive(self.user_radius, "user_radius")
        positive(self.user_height, "user_height")
        non_negative(self.cane_radius, "cane_radius")
        positive(self.cane_height, "cane_height")
        non_negative(self.margin, "margin")

    def user_position(self, cane_angle: float = 0.0) -> Tuple[float, float]:
        """The user's centre (x, y) in the body frame for the cane angle phi."""
        return (
            -self.hinge_offset - self.cane_length * math.cos(cane_angle),
            -self.cane_length * math.sin(cane_angle),
        )


@dataclass(frozen=True)
class BodyFilterResult:
    """points: the cloud without the user's and the cane's returns (NaN rows kept: the crop
    counts them as no-returns); n_user, n_cane: returns removed from each volume;
    cane_angle: the angle used (the nominal 0 when none was measured); measured: whether it
    was."""

    points: NDArray[Any]
    n_user: int
    n_cane: int
    cane_angle: float
    measured: bool

    @property
    def n_removed(self) -> int:
        return self.n_user + self.n_cane


class BodyFilter:
    """Removes the user's and the cane's returns from body-frame clouds."""

    def __init__(self, config: Optional[BodyFilterConfig] = None) -> None:
        if config is None:
            config = BodyFilterConfig()
        if not isinstance(config, BodyFilterConfig):
            raise TypeError(f"config must be a BodyFilterConfig, got {type(config).__name__}")
        self.config = config

    def __call__(self, cloud: Any, cane_angle: Optional[float] = None) -> BodyFilterResult:
        """cloud: (n, 3) float32/float64 body-frame points; cane_angle: measured phi (rad) or
        None for the nominal straight cane. Returns the kept rows, in input order."""
        points = as_cloud(cloud, "cloud")
        measured = cane_angle is not None
        phi = finite(cane_angle, "cane_angle") if measured else 0.0
        cfg = self.config
        hx, hy = -cfg.hinge_offset, 0.0
        ux, uy = cfg.user_position(phi)
        r_user = cfg.user_radius + cfg.margin
        r_cane = cfg.cane_radius + cfg.margin
        reach = max(r_user, r_cane)
        # Only the points in the bounding box of both volumes get the exact tests (NaN rows
        # compare False and are kept for the crop to count).
        x, y, z = points[:, 0], points[:, 1], points[:, 2]
        box = (
            (x >= min(hx, ux) - reach)
            & (x <= max(hx, ux) + reach)
            & (y >= min(hy, uy) - reach)
            & (y <= max(hy, uy) + reach)
        )
        near = np.flatnonzero(box)
        if near.size == 0:
            return BodyFilterResult(points, 0, 0, phi, measured)
        px = x[near].astype(np.float64)
        py = y[near].astype(np.float64)
        pz = z[near].astype(np.float64)
        in_user = ((px - ux) ** 2 + (py - uy) ** 2 <= r_user * r_user) & (
            pz <= cfg.user_height + cfg.margin
        )
        dx, dy = ux - hx, uy - hy
        t = np.clip(((px - hx) * dx + (py - hy) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        cane_d2 = (px - hx - t * dx) ** 2 + (py - hy - t * dy) ** 2
        in_cane = (cane_d2 <= r_cane * r_cane) & (pz <= cfg.cane_height + cfg.margin) & ~in_user
        removed = near[in_user | in_cane]
        if removed.size == 0:
            return BodyFilterResult(points, 0, 0, phi, measured)
        keep = np.ones(points.shape[0], dtype=bool)
        keep[removed] = False
        return BodyFilterResult(points[keep], int(in_user.sum()), int(in_cane.sum()), phi, measured)
