"""The impulse-adaptive force-compliance velocity (paper eqs. 10-11).

`ForceCompliance` turns the stream of estimated user wrenches (Fx, Fy, Mz) into the
force-compliance velocity v_tgt that the FC-MPC tracks.

The configuration refuses values outside physical ranges (`ForceConfig.RANGES`): a virtual mass
of 5e-324 kg is not a robot, and its inverse overflows. Within those ranges, and with wrench
components saturated at `MAX_WRENCH`, every intermediate value is finite, so v_tgt always is.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass
from typing import Any, ClassVar, Deque, Dict, Optional, Tuple

import numpy as np

from .._validation import in_interval, integer_at_least, real_array

__all__ = ["MAX_WRENCH", "ForceCompliance", "ForceConfig"]

#: |Fx|, |Fy|, |Mz| (N, N m) beyond this are saturated: no person pushes a cane that hard, and
#: the bound keeps the impulse finite over any window the configuration allows.
MAX_WRENCH = 1e6


@dataclass(frozen=True)
class ForceConfig:
    """Parameters of the impulse-adaptive force compliance (eqs. 10-11).

    Attributes
    ----------
    dt : float
        Period of the wrench stream, s (the estimator's rate).
    window : int
        N_r, samples over which the impulse is accumulated.
    gamma : float
        Impulse forgetting factor in (0, 1].
    mass : float
        m of W = diag(m, m, Jz), kg.
    yaw_inertia : float
        Jz of W, kg m^2.
    force_deadband : float
        |Fx| or |Fy| below this (N) sets that component of v_tgt to zero.
    moment_deadband : float
        |Mz| below this (N m) sets wz of v_tgt to zero.
    max_velocity : tuple of 3 floats
        Limits on |vx|, |vy| (m/s) and |wz| (rad/s).
    max_acceleration : tuple of 3 floats, optional
        Limits on the change of v_tgt per second; None leaves it unlimited.
    initial_velocity : str
        v_tgt0 of eq. 11: "history" (the paper's: the velocity at the start of the window,
        N_r samples ago, so the robot answers a push like a free body of inertia W) or "zero"
        (v_tgt = W^-1 L_N, a leaky admittance that settles at a speed proportional to the
        force).
    """

    #: Closed physical ranges (low, high) of the scalar fields and of each limit's entries.
    RANGES: ClassVar[Dict[str, Tuple[float, float]]] = {
        "dt": (1e-5, 1.0),
        "window": (1, 10_000),
        "mass": (0.1, 1e4),
        "yaw_inertia": (1e-3, 1e4),
        "force_deadband": (0.0, 1e4),
        "moment_deadband": (0.0, 1e4),
        "max_velocity": (1e-6, 1e3),
        "max_acceleration": (1e-6, 1e5),
    }

    dt: float = 0.005
    window: int = 40
    gamma: float = 0.98
    mass: float = 12.0
    yaw_inertia: float = 0.45
    force_deadband: float = 4.0
    moment_deadband: float = 1.0
    max_velocity: Tuple[float, float, float] = (0.6, 0.4, 0.8)
    max_acceleration: Optional[Tuple[float, float, float]] = (1.5, 1.5, 3.0)
    initial_velocity: str = "history"

    def __post_init__(self) -> None:
        ranges = self.RANGES
        for name in ("dt", "mass", "yaw_inertia", "force_deadband", "moment_deadband"):
            low, high = ranges[name]
            in_interval(getattr(self, name), name, low, high, False, False)
        window = integer_at_least(self.window, "window", 1)
        if window > ranges["window"][1]:
            raise ValueError(f"window must be in [1, {ranges['window'][1]}], got {window}")
        in_interval(self.gamma, "gamma", 0.0, 1.0, True, False)
        object.__setattr__(
            self, "max_velocity", _limit_triple(self.max_velocity, "max_velocity", ranges)
        )
        if self.max_acceleration is not None:
            limits = _limit_triple(self.max_acceleration, "max_acceleration", ranges)
            object.__setattr__(self, "max_acceleration", limits)
        if self.initial_velocity not in ("history", "zero"):
            raise ValueError(
                f"initial_velocity must be 'history' or 'zero', got {self.initial_velocity!r}"
            )


def _limit_triple(
    value: Any, name: str, ranges: Dict[str, Tuple[float, float]]
) -> Tuple[float, float, float]:
    limits = real_array(value, name, shape=(3,), allow_nonfinite=False)
    low, high = ranges[name]
    if np.any(limits < low) or np.any(limits > high):
        raise ValueError(f"{name} entries must be in [{low:g}, {high:g}], got {tuple(limits)}")
    return (float(limits[0]), float(limits[1]), float(limits[2]))


class ForceCompliance:
    """The force-compliance velocity v_tgt from a stream of estimated wrenches (eqs. 10-11).

    Each `update` takes the current estimate of the user's wrench and returns
    ``v_tgt = v_tgt0 + W^-1 L_N`` with ``L_N = sum_{n=N-N_r+1}^{N} gamma^(N-n) [Fx, Fy, Mz]_n dt``
    (only samples since the last `reset` count). A component whose force (moment) is inside the
    dead-band is zero; the result is clipped to the velocity limits and, if set, rate-limited.

    One object may be shared between threads: its calls are serialised by a lock.
    """

    def __init__(self, config: Optional[ForceConfig] = None) -> None:
        if config is None:
            config = ForceConfig()
        if not isinstance(config, ForceConfig):
            raise TypeError(f"config must be a ForceConfig, got {type(config).__name__}")
        self.config = config
        self._inv_w = 1.0 / np.array([config.mass, config.mass, config.yaw_inertia])
        self._limits = np.asarray(config.max_velocity, dtype=float)
        self._step_limit = (
            None
            if config.max_acceleration is None
            else np.asarray(config.max_acceleration, dtype=float) * config.dt
        )
        self._deadband = np.array(
            [config.force_deadband, config.force_deadband, config.moment_deadband]
        )
        self._weights = config.gamma ** np.arange(config.window, dtype=float)
        self._lock = threading.Lock()
        self.reset()

    def reset(self) -> None:
        """Forget every sample and set v_tgt to zero."""
        with self._lock:
            self._reset()

    def _reset(self) -> None:
        n = self.config.window
        self._wrenches: Deque[np.ndarray] = deque(maxlen=n)
        # Velocities of the last N_r steps: the oldest is v_tgt0, the velocity just before the
        # window's first sample acted.
        self._velocities: Deque[np.ndarray] = deque([np.zeros(3)] * n, maxlen=n)
        self._v = np.zeros(3)
        self._impulse = np.zeros(3)

    @property
    def velocity(self) -> np.ndarray:
        """(3,) the last v_tgt = (vx, vy, wz)."""
        return self._v.copy()

    @property
    def impulse(self) -> np.ndarray:
        """(3,) the last L_N = (Lx, Ly, Lz)."""
        return self._impulse.copy()

    def update(self, wrench: Any, velocity: Optional[Any] = None) -> np.ndarray:
        """Add one wrench sample and return v_tgt.

        Parameters
        ----------
        wrench : (6,) or (3,) array
            The base wrench (Fx, Fy, Fz, Mx, My, Mz), or just (Fx, Fy, Mz).
        velocity : (3,) array, optional
            The robot's current body velocity (vx, vy, wz), used as v_tgt0 N_r samples later
            in "history" mode; None uses the v_tgt returned now (the robot is assumed to track
            it).

        Returns
        -------
        (3,) array
            v_tgt = (vx, vy, wz), finite and within the limits.
        """
        w = real_array(wrench, "wrench", allow_nonfinite=False)
        if w.shape == (6,):
            w = w[[0, 1, 5]]
        elif w.shape != (3,):
            raise ValueError(f"wrench must have shape (6,) or (3,), got {w.shape}")
        measured = None
        if velocity is not None:
            measured = real_array(velocity, "velocity", shape=(3,), allow_nonfinite=False)
        w = np.clip(w, -MAX_WRENCH, MAX_WRENCH)
        with self._lock:
            return self._update(w, measured)

    def _update(self, w: np.ndarray, measured: Optional[np.ndarray]) -> np.ndarray:
        cfg = self.config
        self._wrenches.append(w.copy())
        samples = np.array(self._wrenches)[::-1]  # newest first, weight gamma^(N-n)
        self._impulse = self._weights[: len(samples)] @ samples * cfg.dt
        if cfg.initial_velocity == "history":
            v0 = self._velocities[0]
        else:
            v0 = np.zeros(3)
        with np.errstate(over="ignore"):  # an overflow to inf is clipped to the limit below
            target = v0 + self._inv_w * self._impulse
        target = np.where(np.abs(w) < self._deadband, 0.0, target)
        target = np.clip(target, -self._limits, self._limits)
        if self._step_limit is not None:
            target = self._v + np.clip(target - self._v, -self._step_limit, self._step_limit)
        if not np.isfinite(target).all():  # cannot happen within the ranges; never emitted
            target = np.zeros(3)
        self._v = target
        self._velocities.append(target.copy() if measured is None else measured.copy())
        return self._v.copy()
