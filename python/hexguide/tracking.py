"""Obstacle tracking and prediction (Section III.B(3)).

Each LiDAR frame's ellipses ``(m, 5)`` are matched to the tracks by the Hungarian method on centre
distance with the gate ``d_max`` (eqs. 30-31), every track is a 9-state Kalman filter over the
constant-acceleration transition of eq. 32 (run as an interacting multiple model of static,
constant-velocity and constant-acceleration hypotheses, so that static obstacles stay still),
and :meth:`ObstacleTracker.predict` returns every track's ellipse over the MPC horizon. The
filtering and the track bookkeeping run in C++ (``_core.ObstacleTrackSet``) for all tracks at
once; this module validates the input and does the association.
"""

from __future__ import annotations

import enum
import threading
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from . import _core
from ._validation import (
    AXIS_RANGE,
    MAX_COORDINATE,
    finite,
    integer_at_least,
    non_negative,
    positive,
    real,
    real_array,
)

__all__ = [
    "ObstacleTracker",
    "Prediction",
    "TrackStatus",
    "TrackerConfig",
    "TrackerStatus",
    "Tracks",
]

# The scalar fields TrackerConfig passes to the C++ filter (_core.ObstacleFilterConfig), by the
# check they need.
_FILTER_POSITIVE = (
    "sigma_position",
    "sigma_axis",
    "sigma_theta",
    "sigma_velocity0",
    "sigma_acceleration0",
    "min_axis",
)
_FILTER_NON_NEGATIVE = ("q_static", "q_velocity", "q_jerk", "q_axis", "q_theta")

# A detection outside _validation's ranges (centre, semi-axes) is a sensor or frame fault, and the
# filter's covariances would overflow to NaN on it, so it is dropped and counted instead; a
# prediction step beyond a minute and noise intensities beyond 1e6 are refused.
_MAX_PREDICT_DT = 60.0
_MAX_NOISE = 1e6

#: A missed track whose centre lies within this distance (m) of a settled ellipse's axes (the
#: ellipse grown by it on both) has become that structure: a wall's or a post's old track, or
#: a walker who stopped. About two cells of the map's 5 cm, and far less than a walker's width.
SETTLED_MARGIN = 0.1

#: `TrackerConfig.motion_model`'s choices and the C++ filter's `single_model` of each: the IMM
#: of all three models, or one `_core.MotionModel` alone, by its name ("constant-velocity").
MOTION_MODELS = {
    "imm": -1,
    **{
        name.lower().replace("_", "-"): int(model)
        for name, model in _core.MotionModel.__members__.items()
    },
}

# Cost of a pair outside the gate: large enough that the assignment first maximises the number
# of pairs inside the gate, finite so scipy accepts it.
_OUTSIDE_GATE = 1e9


class TrackStatus(enum.IntEnum):
    """Lifecycle state of a track."""

    TENTATIVE = 0
    CONFIRMED = 1
    COASTING = 2


def _triple(value: Any, name: str) -> Tuple[float, float, float]:
    array = real_array(value, name, shape=(3,), allow_nonfinite=False)
    return (float(array[0]), float(array[1]), float(array[2]))


# The C++ structs hold the defaults of the filter and lifecycle fields; TrackerConfig reads them
# from there so that each is written once (cpp/include/hexguide/obstacle_filter.hpp).
_FILTER_DEFAULTS = _core.ObstacleFilterConfig()
_LIFECYCLE_DEFAULTS = _core.TrackLifecycleConfig()


@dataclass(frozen=True)
class TrackerConfig:
    """Association, lifecycle and noise parameters of :class:`ObstacleTracker`.

    Distances in m, times in s. The filter and lifecycle fields default to the C++ structs
    ``ObstacleFilterConfig`` and ``TrackLifecycleConfig`` (cpp/include/hexguide/
    obstacle_filter.hpp, where each is explained); the association and reporting fields are
    Python-only. See docs/tracking.md for how the defaults were chosen.
    """

    d_max: float = 1.0
    """Gate (eq. 31): a detection further than this from a track's predicted centre cannot
    update it."""
    gate_sigmas: float = 4.0
    """The gate of each track is tightened to this many standard deviations of its predicted
    centre (measurement noise included), so a confident track ignores clutter that a fresh one
    could still need to accept; ``inf`` keeps the fixed ``d_max``."""
    confirm_hits: int = _LIFECYCLE_DEFAULTS.confirm_hits
    """Hits after which a tentative track is confirmed (and reported)."""
    tentative_timeout: float = _LIFECYCLE_DEFAULTS.tentative_timeout
    """A tentative track without a hit for longer than this is deleted."""
    coast_timeout: float = _LIFECYCLE_DEFAULTS.coast_timeout
    """A confirmed track coasts (is predicted) without hits for at most this long."""
    inflate_sigmas: float = 0.0
    """Default number of position standard deviations added to predicted semi-axes."""
    growth_sigmas: float = 0.5
    """Default number of standard deviations of the uncertainty the prediction adds over the
    horizon, sqrt(sigma(T)^2 - sigma(0)^2) of the centre along its worst direction, added to the
    predicted semi-axes of moving obstacles: fully when the static model's probability is at
    most 0.1, not at all from 0.5 up (a box settles near 0.9), linearly in between. A walker's
    ellipses widen as the prediction reaches further; a static obstacle's and every step-0
    ellipse stay the fitted ones. Half a standard deviation: at one, today's planner failed 5
    of 12 guided closed-loop runs among walkers, at a half 1 (docs/tracking.md)."""
    include_tentative: bool = False
    """Default of :meth:`ObstacleTracker.predict`: report tentative tracks too."""
    sigma_position: float = _FILTER_DEFAULTS.sigma_position
    sigma_axis: float = _FILTER_DEFAULTS.sigma_axis
    sigma_theta: float = _FILTER_DEFAULTS.sigma_theta
    q_static: float = _FILTER_DEFAULTS.q_static
    q_velocity: float = _FILTER_DEFAULTS.q_velocity
    q_jerk: float = _FILTER_DEFAULTS.q_jerk
    q_axis: float = _FILTER_DEFAULTS.q_axis
    q_theta: float = _FILTER_DEFAULTS.q_theta
    sigma_velocity0: float = _FILTER_DEFAULTS.sigma_velocity0
    sigma_acceleration0: float = _FILTER_DEFAULTS.sigma_acceleration0
    initial_probability: Tuple[float, float, float] = _triple(
        _FILTER_DEFAULTS.initial_probability, "initial_probability"
    )
    """Prior of a new track over (static, constant velocity, constant acceleration)."""
    leave_rate: Tuple[float, float, float] = _triple(_FILTER_DEFAULTS.leave_rate, "leave_rate")
    """Rate (1/s) of leaving each motion model."""
    motion_model: str = next(
        name for name, model in MOTION_MODELS.items() if model == _FILTER_DEFAULTS.single_model
    )
    """``"imm"``: the three motion models interacting. ``"constant-acceleration"``: the paper's
    single Kalman filter of eq. 32 alone, and ``"constant-velocity"`` or ``"static"`` the other
    models alone, for the ablations (initial_probability and leave_rate are then not used)."""
    min_axis: float = _FILTER_DEFAULTS.min_axis

    def __post_init__(self) -> None:
        positive(self.d_max, "d_max")
        if not real(self.gate_sigmas, "gate_sigmas") > 0.0:
            raise ValueError(f"gate_sigmas must be > 0, got {self.gate_sigmas}")
        integer_at_least(self.confirm_hits, "confirm_hits", 1)
        non_negative(self.tentative_timeout, "tentative_timeout")
        non_negative(self.coast_timeout, "coast_timeout")
        non_negative(self.inflate_sigmas, "inflate_sigmas")
        non_negative(self.growth_sigmas, "growth_sigmas")
        if not isinstance(self.include_tentative, bool):
            raise TypeError("include_tentative must be a bool")
        for name in _FILTER_POSITIVE:
            positive(getattr(self, name), name)
        for name in _FILTER_NON_NEGATIVE:
            value = non_negative(getattr(self, name), name)
            if value > _MAX_NOISE:
                raise ValueError(f"{name} must be <= {_MAX_NOISE:g}, got {value}")
        for name in _FILTER_POSITIVE:
            value = getattr(self, name)
            if value > AXIS_RANGE[1]:
                raise ValueError(f"{name} must be <= {AXIS_RANGE[1]:g}, got {value}")
        prior = _triple(self.initial_probability, "initial_probability")
        if any(p <= 0.0 for p in prior) or abs(sum(prior) - 1.0) > 1e-6:
            raise ValueError(f"initial_probability must be > 0 and sum to 1, got {prior}")
        rates = _triple(self.leave_rate, "leave_rate")
        if any(r < 0.0 for r in rates):
            raise ValueError(f"leave_rate must be >= 0, got {rates}")
        object.__setattr__(self, "initial_probability", prior)
        object.__setattr__(self, "leave_rate", rates)
        if not isinstance(self.motion_model, str):
            raise TypeError(f"motion_model must be a str, got {type(self.motion_model).__name__}")
        if self.motion_model not in MOTION_MODELS:
            raise ValueError(
                f"motion_model must be one of {', '.join(MOTION_MODELS)}, got {self.motion_model!r}"
            )

    def filter_config(self) -> Any:
        """The C++ filter parameters (``_core.ObstacleFilterConfig``)."""
        config = _core.ObstacleFilterConfig()
        for name in _FILTER_POSITIVE + _FILTER_NON_NEGATIVE:
            setattr(config, name, float(getattr(self, name)))
        config.initial_probability = list(self.initial_probability)
        config.leave_rate = list(self.leave_rate)
        config.single_model = MOTION_MODELS[self.motion_model]
        return config

    def lifecycle_config(self) -> Any:
        config = _core.TrackLifecycleConfig()
        config.confirm_hits = int(self.confirm_hits)
        config.tentative_timeout = float(self.tentative_timeout)
        config.coast_timeout = float(self.coast_timeout)
        return config


@dataclass(frozen=True)
class TrackerStatus:
    """Counters since the tracker was made (or reset)."""

    frames: int = 0
    """Frames processed."""
    frames_dropped_stale: int = 0
    """Frames ignored because their time stamp did not increase."""
    rows_dropped_nonfinite: int = 0
    """Ellipse rows ignored because they held NaN or inf."""
    rows_dropped_out_of_range: int = 0
    """Finite ellipse rows ignored because a centre lay beyond 1e9 m or a semi-axis beyond
    1e6 m."""
    tracks_born: int = 0
    tracks_alive: int = 0
    tracks_confirmed: int = 0
    """Tracks currently confirmed or coasting."""
    last_time: Optional[float] = None
    tracks_settled: int = 0
    """Missed tracks deleted because they lay inside a frame's settled structure."""

    @property
    def tracks_deleted(self) -> int:
        return self.tracks_born - self.tracks_alive


class Prediction(tuple):
    """``(ids (m,), ellipses (m, steps + 1, 5))``, with each track's ``velocities (m, 2)`` and
    ``status (m,)`` as attributes. Unpacks as the pair the MPC expects."""

    velocities: NDArray[np.float64]
    status: NDArray[np.int8]

    def __new__(
        cls,
        ids: NDArray[np.int64],
        ellipses: NDArray[np.float64],
        velocities: NDArray[np.float64],
        status: NDArray[np.int8],
    ) -> Prediction:
        self = super().__new__(cls, (ids, ellipses))
        self.velocities = velocities
        self.status = status
        return self

    def __reduce__(self) -> Tuple[Any, Tuple[Any, ...]]:
        # tuple's own reduction would call __new__ with the pair only
        return (Prediction, (self[0], self[1], self.velocities, self.status))

    def __deepcopy__(self, memo: Dict[int, Any]) -> Prediction:
        return Prediction(
            self[0].copy(), self[1].copy(), self.velocities.copy(), self.status.copy()
        )

    @property
    def ids(self) -> NDArray[np.int64]:
        return self[0]

    @property
    def ellipses(self) -> NDArray[np.float64]:
        return self[1]


@dataclass(frozen=True)
class Tracks:
    """Every live track at the last frame, tentative ones included."""

    ids: NDArray[np.int64]
    status: NDArray[np.int8]
    hits: NDArray[np.int32]
    last_hit: NDArray[np.float64]
    states: NDArray[np.float64] = field(repr=False)
    """(n, 9): x, y, vx, vy, ax, ay, a, b, theta (the filter's labelling, not normalised)."""
    probabilities: NDArray[np.float64] = field(repr=False)
    """(n, 3): static, constant velocity, constant acceleration."""


class ObstacleTracker:
    """Tracks the perception stage's ellipses and predicts them over the MPC horizon.

    One tracker may be shared by threads: every call holds the tracker's lock, so calls are
    serialised in the order they take it (a frame that arrives after a later one is counted
    stale, never an error).

    >>> tracker = ObstacleTracker()
    >>> tracker.update(0.0, [[1.0, 2.0, 0.3, 0.2, 0.0]])  # doctest: +ELLIPSIS
    TrackerStatus(...)
    >>> ids, ellipses = tracker.predict(20, 0.1, include_tentative=True)
    >>> ellipses.shape
    (1, 21, 5)
    """

    def __init__(self, config: Optional[TrackerConfig] = None) -> None:
        if config is None:
            config = TrackerConfig()
        if not isinstance(config, TrackerConfig):
            raise TypeError(f"config must be a TrackerConfig, got {type(config).__name__}")
        self._config = config
        self._set = _core.ObstacleTrackSet(config.filter_config(), config.lifecycle_config())
        self._frames = 0
        self._stale = 0
        self._nonfinite = 0
        self._out_of_range = 0
        self._born0 = 0
        self._settled = 0
        self._lock = threading.RLock()

    @property
    def config(self) -> TrackerConfig:
        return self._config

    def reset(self) -> None:
        """Forget every track, the clock and the counters (ids keep increasing)."""
        with self._lock:
            self._set.clear()
            self._frames = self._stale = self._nonfinite = self._out_of_range = 0
            self._settled = 0
            self._born0 = self._set.next_id

    @property
    def last_time(self) -> Optional[float]:
        """Stamp of the last frame taken (None before the first or after a reset)."""
        with self._lock:
            return float(self._set.time) if self._set.has_time else None

    @property
    def status(self) -> TrackerStatus:
        with self._lock:
            statuses = self._set.statuses()
            return TrackerStatus(
                frames=self._frames,
                frames_dropped_stale=self._stale,
                rows_dropped_nonfinite=self._nonfinite,
                rows_dropped_out_of_range=self._out_of_range,
                tracks_born=int(self._set.next_id) - self._born0,
                tracks_alive=int(statuses.size),
                tracks_confirmed=int(np.count_nonzero(statuses != TrackStatus.TENTATIVE)),
                last_time=self.last_time,
                tracks_settled=self._settled,
            )

    def update(self, t: float, ellipses: Any, settled: Any = None) -> TrackerStatus:
        """Take the ellipses of the frame stamped ``t`` (s).

        Parameters
        ----------
        t : float
            Time stamp of the frame; tracks are predicted by the real time since the last frame.
            A frame whose stamp does not increase is ignored and counted
            (``frames_dropped_stale``).
        ellipses : array_like, shape (m, 5)
            ``(cx, cy, a, b, theta)`` rows; any labelling of an ellipse is accepted. Rows with
            NaN or inf are dropped and counted (``rows_dropped_nonfinite``); a finite row with a
            semi-axis <= 0 raises ValueError.
        settled : array_like, shape (k, 5), optional
            Ellipses of static structure that the frame does not give the tracker to follow
            (the perception stage's ``ellipse_structure``). A track that no detection of this
            frame updated and whose centre lies inside one of them, grown by
            ``SETTLED_MARGIN``, is an object that has settled into the structure: it is
            deleted (``tracks_settled``) rather than left to coast on its last velocity. Rows
            with NaN or inf are ignored.

        Returns
        -------
        TrackerStatus
        """
        t = finite(t, "t")
        detections, dropped = _finite_ellipses(ellipses, "ellipses")
        in_range = (np.abs(detections[:, :2]) <= MAX_COORDINATE).all(axis=1) & (
            detections[:, 2:4] <= AXIS_RANGE[1]
        ).all(axis=1)
        far = int(in_range.size - np.count_nonzero(in_range))
        if far:
            detections = np.ascontiguousarray(detections[in_range])
        structure = None if settled is None else _finite_ellipses(settled, "settled")[0]
        with self._lock:
            if self._set.has_time and t <= self._set.time:
                self._stale += 1
                return self.status
            self._nonfinite += dropped
            self._out_of_range += far
            self._set.advance(t)
            track_rows, det_rows = self._associate(detections)
            self._set.apply(track_rows, det_rows, detections)
            if structure is not None and structure.shape[0] and self._set.size:
                self._retire_settled(t, structure)
            self._frames += 1
            return self.status

    def _retire_settled(self, t: float, structure: NDArray[np.float64]) -> None:
        _ids, _status, _hits, last_hit, states, _p = self._set.tracks()
        missed = np.flatnonzero(last_hit < t)
        if missed.size == 0:
            return
        centres = states[missed, :2]
        dx = centres[:, None, 0] - structure[None, :, 0]
        dy = centres[:, None, 1] - structure[None, :, 1]
        c, s = np.cos(structure[:, 4]), np.sin(structure[:, 4])
        u = (c * dx + s * dy) / (structure[:, 2] + SETTLED_MARGIN)
        v = (-s * dx + c * dy) / (structure[:, 3] + SETTLED_MARGIN)
        inside = (u * u + v * v <= 1.0).any(axis=1)
        if inside.any():
            self._set.erase(missed[inside])
            self._settled += int(np.count_nonzero(inside))

    def _associate(self, detections: NDArray[np.float64]) -> Tuple[NDArray[Any], NDArray[Any]]:
        n, m = self._set.size, detections.shape[0]
        if n == 0 or m == 0:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty
        # eq. 30 from the tracks' centres predicted to this frame, gated as in eq. 31.
        cost = self._set.gated_distances(
            detections, self._config.d_max, self._config.gate_sigmas, _OUTSIDE_GATE
        )
        tentative = self._set.statuses() == TrackStatus.TENTATIVE
        if tentative.any() and not tentative.all():
            # Established tracks choose first, so a tentative track (often clutter) can never
            # take a detection from one.
            rows_a, cols_a = _match(cost, np.flatnonzero(~tentative), np.arange(m))
            free = np.ones(m, dtype=bool)
            free[cols_a] = False
            rows_b, cols_b = _match(cost, np.flatnonzero(tentative), np.flatnonzero(free))
            return np.concatenate([rows_a, rows_b]), np.concatenate([cols_a, cols_b])
        return _match(cost, np.arange(n), np.arange(m))

    def predict(
        self,
        steps: int,
        dt: float,
        inflate_sigmas: Optional[float] = None,
        include_tentative: Optional[bool] = None,
        growth_sigmas: Optional[float] = None,
    ) -> Prediction:
        """Predicted ellipses of the reported tracks at 0, dt, ..., steps * dt after the last frame.

        Parameters
        ----------
        steps : int
            Horizon Z (>= 0); ``steps + 1`` ellipses per track.
        dt : float
            Step of the horizon (s, > 0).
        inflate_sigmas : float, optional
            Semi-axes are grown by this many standard deviations of the predicted position
            (largest principal direction); default ``config.inflate_sigmas``.
        include_tentative : bool, optional
            Also report tentative tracks; default ``config.include_tentative``.
        growth_sigmas : float, optional
            Semi-axes also grow by this many standard deviations of the position uncertainty
            the prediction adds since the last frame; default ``config.growth_sigmas``.

        Returns
        -------
        Prediction
            ``ids (m,)`` int64 and ``ellipses (m, steps + 1, 5)`` in the ellipse contract
            (a >= b > 0, theta in (-pi/2, pi/2]); ``.velocities (m, 2)`` and ``.status (m,)``.
        """
        steps = integer_at_least(steps, "steps", 0)
        dt = positive(dt, "dt")
        if dt > _MAX_PREDICT_DT:
            raise ValueError(f"dt must be <= {_MAX_PREDICT_DT:g} s, got {dt}")
        if inflate_sigmas is None:
            inflate_sigmas = self._config.inflate_sigmas
        inflate_sigmas = non_negative(inflate_sigmas, "inflate_sigmas")
        if growth_sigmas is None:
            growth_sigmas = self._config.growth_sigmas
        growth_sigmas = non_negative(growth_sigmas, "growth_sigmas")
        if include_tentative is None:
            include_tentative = self._config.include_tentative
        if not isinstance(include_tentative, (bool, np.bool_)):
            raise TypeError("include_tentative must be a bool")
        with self._lock:
            ids, ellipses, velocities, status = self._set.predict(
                steps, dt, inflate_sigmas, bool(include_tentative), growth_sigmas
            )
        return Prediction(ids, ellipses, velocities, status)

    def tracks(self) -> Tracks:
        """Every live track (tentative included) with its filter state."""
        with self._lock:
            ids, status, hits, last_hit, states, probabilities = self._set.tracks()
        return Tracks(ids, status, hits, last_hit, states, probabilities)

    def __len__(self) -> int:
        with self._lock:
            return int(self._set.size)

    def __repr__(self) -> str:
        s = self.status
        return f"ObstacleTracker(tracks={s.tracks_alive}, confirmed={s.tracks_confirmed})"


def _match(
    cost: NDArray[np.float64], rows: NDArray[Any], cols: NDArray[Any]
) -> Tuple[NDArray[Any], NDArray[Any]]:
    """Hungarian matching of the given track rows and detection columns inside the gate."""
    if rows.size == 0 or cols.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    sub = cost[np.ix_(rows, cols)]
    r, c = linear_sum_assignment(sub)
    inside = sub[r, c] < _OUTSIDE_GATE
    return rows[r[inside]], cols[c[inside]]


def _finite_ellipses(value: Any, name: str) -> Tuple[NDArray[np.float64], int]:
    """The finite rows of the ellipses `value` (m, 5) and how many were not; a wrong shape or a
    finite row with a semi-axis <= 0 raises ValueError naming `name`."""
    rows = real_array(value, name)
    if rows.size == 0:
        return np.zeros((0, 5)), 0
    if rows.ndim != 2 or rows.shape[1] != 5:
        raise ValueError(f"{name} must have shape (m, 5), got {rows.shape}")
    keep = np.isfinite(rows).all(axis=1)
    dropped = int(keep.size - np.count_nonzero(keep))
    if dropped:
        rows = np.ascontiguousarray(rows[keep])
    if rows.shape[0] and not (rows[:, 2:4] > 0.0).all():
        bad = int(np.flatnonzero((rows[:, 2:4] <= 0.0).any(axis=1))[0])
        raise ValueError(f"{name} must have semi-axes a, b > 0; got {rows[bad].tolist()}")
    return rows, dropped
