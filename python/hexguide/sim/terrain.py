"""Ground that is not flat: slopes, ramps, curbs and steps, drop-offs and rough ground, as a height
field z = h(x, y) in the world frame, and the ray caster the simulated LiDAR uses against it.

A terrain is a sum of features:

- `Slope`: a tilted plane through a point (a street that rises or falls).
- `Ramp`: a band that rises (or falls) at a constant slope from a foot line for a length, then
  stays at its end height (a kerb ramp, a wheelchair ramp).
- `Step`: a rectangle raised or lowered by a height (a curb or a platform when raised; the
  street beyond a platform edge, a pit or a stair down when lowered), with vertical faces.
- `Rough`: a smooth random field bounded by an amplitude (cobbles, broken asphalt).

Ray casting marches each ray through the slab of heights the terrain can take, at horizontal
steps shorter than any feature, and refines the first crossing by bisection, so a vertical face
is hit where it stands. Rays are vectorised; rays that leave the slab upwards stop early.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple, Union

import numpy as np
from numpy.typing import NDArray

from .._validation import finite, finite_tuple, integer_at_least, non_negative, positive

__all__ = ["Ramp", "Rough", "Slope", "Step", "Terrain", "TerrainFeature"]


def _pair(value: object, name: str) -> Tuple[float, float]:
    x, y = finite_tuple(value, name, ("x", "y"))
    return x, y


@dataclass(frozen=True)
class Slope:
    """A plane of gradient (dz/dx, dz/dy) through `origin`, where it has height 0."""

    gradient: Tuple[float, float]
    origin: Tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "gradient", _pair(self.gradient, "gradient"))
        object.__setattr__(self, "origin", _pair(self.origin, "origin"))

    def height(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        gx, gy = self.gradient
        return gx * (x - self.origin[0]) + gy * (y - self.origin[1])

    def bounds(self, center: Tuple[float, float], radius: float) -> Tuple[float, float]:
        here = float(self.height(np.array(center[0]), np.array(center[1])))
        reach = math.hypot(*self.gradient) * radius
        return here - reach, here + reach


@dataclass(frozen=True)
class Ramp:
    """Height slope * clip(u, 0, length) where u is the distance past the foot line through
    `foot` along `yaw` (the uphill direction for a positive slope), limited to |v| <= width / 2
    across it; outside that band the ramp adds nothing."""

    foot: Tuple[float, float]
    yaw: float
    slope: float
    length: float
    width: float = math.inf

    def __post_init__(self) -> None:
        object.__setattr__(self, "foot", _pair(self.foot, "foot"))
        object.__setattr__(self, "yaw", finite(self.yaw, "yaw"))
        object.__setattr__(self, "slope", finite(self.slope, "slope"))
        object.__setattr__(self, "length", positive(self.length, "length"))
        if not self.width > 0.0:
            raise ValueError(f"width must be > 0, got {self.width}")

    def height(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.foot[0], y - self.foot[1]
        u = c * dx + s * dy
        v = c * dy - s * dx
        rise = self.slope * np.clip(u, 0.0, self.length)
        return np.where(np.abs(v) <= 0.5 * self.width, rise, 0.0)

    def bounds(self, center: Tuple[float, float], radius: float) -> Tuple[float, float]:
        top = self.slope * self.length
        return min(0.0, top), max(0.0, top)


@dataclass(frozen=True)
class Step:
    """A rectangle (centre, size = (length along yaw, width)) raised by `height` (> 0: a curb or
    platform) or lowered (< 0: a pit, a stair down, the street beyond a platform edge)."""

    center: Tuple[float, float]
    size: Tuple[float, float]
    yaw: float
    height_offset: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _pair(self.center, "center"))
        size = finite_tuple(self.size, "size", ("length", "width"))
        positive(size[0], "size[0]")
        positive(size[1], "size[1]")
        object.__setattr__(self, "size", (size[0], size[1]))
        object.__setattr__(self, "yaw", finite(self.yaw, "yaw"))
        offset = finite(self.height_offset, "height_offset")
        if offset == 0.0:
            raise ValueError("height_offset must not be 0")
        object.__setattr__(self, "height_offset", offset)

    def contains(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.bool_]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.center[0], y - self.center[1]
        u = c * dx + s * dy
        v = c * dy - s * dx
        return (np.abs(u) <= 0.5 * self.size[0]) & (np.abs(v) <= 0.5 * self.size[1])

    def height(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.where(self.contains(x, y), self.height_offset, 0.0)

    def bounds(self, center: Tuple[float, float], radius: float) -> Tuple[float, float]:
        return min(0.0, self.height_offset), max(0.0, self.height_offset)

    def edge_distance(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance (m) from each point to the rectangle's boundary (its edges, inside or out)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        dx, dy = x - self.center[0], y - self.center[1]
        u = np.abs(c * dx + s * dy) - 0.5 * self.size[0]
        v = np.abs(c * dy - s * dx) - 0.5 * self.size[1]
        outside = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
        return np.where((u <= 0.0) & (v <= 0.0), -np.maximum(u, v), outside)


@dataclass(frozen=True)
class Rough:
    """A smooth random field of `components` plane waves with wavelengths around `wavelength`,
    scaled so that |h| <= amplitude everywhere (the amplitudes sum to it)."""

    amplitude: float
    wavelength: float = 0.6
    components: int = 12
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", non_negative(self.amplitude, "amplitude"))
        object.__setattr__(self, "wavelength", positive(self.wavelength, "wavelength"))
        object.__setattr__(self, "components", integer_at_least(self.components, "components", 1))
        object.__setattr__(self, "seed", integer_at_least(self.seed, "seed", 0))
        rng = np.random.default_rng(self.seed)
        angle = rng.uniform(0.0, 2.0 * math.pi, self.components)
        wavenumber = 2.0 * math.pi / (self.wavelength * rng.uniform(0.5, 2.0, self.components))
        weight = rng.uniform(0.5, 1.0, self.components)
        object.__setattr__(self, "_kx", wavenumber * np.cos(angle))
        object.__setattr__(self, "_ky", wavenumber * np.sin(angle))
        object.__setattr__(self, "_phase", rng.uniform(0.0, 2.0 * math.pi, self.components))
        object.__setattr__(self, "_weight", self.amplitude * weight / weight.sum())

    def height(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        total = np.zeros(np.broadcast(x, y).shape)
        for kx, ky, phase, weight in zip(self._kx, self._ky, self._phase, self._weight):
            total += weight * np.sin(kx * x + ky * y + phase)
        return total

    def bounds(self, center: Tuple[float, float], radius: float) -> Tuple[float, float]:
        return -self.amplitude, self.amplitude

    @property
    def max_slope(self) -> float:
        """Largest gradient magnitude the field can have (m/m)."""
        return float(np.sum(self._weight * np.hypot(self._kx, self._ky)))


TerrainFeature = Union[Slope, Ramp, Step, Rough]


@dataclass(frozen=True)
class Terrain:
    """Ground height h(x, y) = the sum of the features' heights (world frame, m).

    `march_step` is the horizontal step of the ray march, shorter than the narrowest feature.
    """

    features: Tuple[TerrainFeature, ...] = ()
    march_step: float = 0.05

    def __post_init__(self) -> None:
        features = tuple(self.features)
        for i, feature in enumerate(features):
            if not isinstance(feature, (Slope, Ramp, Step, Rough)):
                raise TypeError(
                    f"features[{i}] must be a Slope, Ramp, Step or Rough, "
                    f"got {type(feature).__name__}"
                )
        object.__setattr__(self, "features", features)
        positive(self.march_step, "march_step")

    def height(self, x: object, y: object) -> NDArray[np.float64]:
        """h at the points (x, y), broadcast together."""
        xs = np.asarray(x, dtype=np.float64)
        ys = np.asarray(y, dtype=np.float64)
        total = np.zeros(np.broadcast(xs, ys).shape)
        for feature in self.features:
            total = total + feature.height(xs, ys)
        return total

    def bounds(self, center: Tuple[float, float], radius: float) -> Tuple[float, float]:
        """(lowest, highest) height the terrain can take within `radius` of `center`."""
        lo = hi = 0.0
        for feature in self.features:
            f_lo, f_hi = feature.bounds(center, radius)
            lo += f_lo
            hi += f_hi
        return lo, hi

    def cast(
        self,
        origin: Tuple[float, float, float],
        dx: NDArray[np.float64],
        dy: NDArray[np.float64],
        dz: NDArray[np.float64],
        max_range: float,
    ) -> NDArray[np.float64]:
        """Distance along each unit ray (dx, dy, dz) from the world point `origin` to the ground;
        inf where the ray does not meet it within max_range."""
        ox, oy, oz = origin
        # Planes are taken out exactly: against z = g . (p - o), a ray's height is linear in t
        # with the slope dz - g . (dx, dy), so only the other features are marched through.
        planes = [f for f in self.features if isinstance(f, Slope)]
        others = Terrain(
            tuple(f for f in self.features if not isinstance(f, Slope)), self.march_step
        )
        gx = sum(f.gradient[0] for f in planes)
        gy = sum(f.gradient[1] for f in planes)
        oz = oz - sum(float(f.height(np.array(ox), np.array(oy))) for f in planes)
        dz = dz - (gx * dx + gy * dy)
        lo, hi = others.bounds((ox, oy), max_range)
        # A margin so a ray enters the slab above the ground and leaves it below (a terrain of
        # planes alone has a slab of zero thickness).
        lo -= 1e-6
        hi += 1e-6
        n = dx.shape[0]
        best = np.full(n, np.inf)
        # The part of each ray inside the slab lo <= z <= hi.
        with np.errstate(divide="ignore", invalid="ignore"):
            t_hi = np.where(dz != 0.0, (hi - oz) / dz, np.where(oz <= hi, -np.inf, np.inf))
            t_lo = np.where(dz != 0.0, (lo - oz) / dz, np.where(oz >= lo, np.inf, -np.inf))
        t_start = np.maximum(np.minimum(t_hi, t_lo), 0.0)
        t_end = np.minimum(np.maximum(t_hi, t_lo), max_range)
        horizontal = np.hypot(dx, dy)
        with np.errstate(divide="ignore"):
            step = np.where(horizontal > 0.0, self.march_step / horizontal, np.inf)
        # Vertical rays (no horizontal motion) meet the ground below the origin at once.
        vertical = horizontal == 0.0
        if vertical.any():
            below = oz - float(others.height(np.array(ox), np.array(oy)))
            hits = vertical & (dz < 0.0) & (below >= 0.0) & (below / np.abs(dz) <= max_range)
            best[hits] = below / np.abs(dz[hits])
        active = np.flatnonzero(~vertical & (t_start < t_end))
        t_prev = t_start[active]

        # The rough fields cost most to evaluate and only matter within their amplitude of the
        # rest: they are evaluated only where the ray is that close to it.
        roughs = [f for f in others.features if isinstance(f, Rough)]
        base = Terrain(tuple(f for f in others.features if not isinstance(f, Rough)))
        amplitude = sum(f.amplitude for f in roughs)

        def above(index: NDArray[np.intp], t: NDArray[np.float64]) -> NDArray[np.float64]:
            px, py = ox + t * dx[index], oy + t * dy[index]
            gap = oz + t * dz[index] - base.height(px, py)
            if roughs:
                near = np.flatnonzero(np.abs(gap) <= amplitude)
                if near.size:
                    detail = sum(f.height(px[near], py[near]) for f in roughs)
                    gap[near] -= detail
            return gap

        gap_prev = above(active, t_prev)
        # A ray that starts below the ground (an origin under a raised step) sees nothing.
        started_below = gap_prev < 0.0
        active, t_prev, gap_prev = (
            active[~started_below],
            t_prev[~started_below],
            gap_prev[~started_below],
        )
        while active.size:
            t_next = np.minimum(t_prev + step[active], t_end[active])
            gap = above(active, t_next)
            crossed = gap <= 0.0
            if crossed.any():
                index = active[crossed]
                lo_t = t_prev[crossed]
                hi_t = t_next[crossed]
                for _ in range(24):  # 5 cm / 2^24: well below a micrometre
                    mid = 0.5 * (lo_t + hi_t)
                    under = above(index, mid) <= 0.0
                    hi_t = np.where(under, mid, hi_t)
                    lo_t = np.where(under, lo_t, mid)
                best[index] = hi_t
            done = crossed | (t_next >= t_end[active])
            keep = ~done
            active, t_prev = active[keep], t_next[keep]
        return best
