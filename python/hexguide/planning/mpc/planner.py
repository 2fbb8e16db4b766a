"""The FC-MPC planner: the real-time SQP on OSQP, with a safe fallback (eqs. 12-23).

Each cycle: check the input, move it into the robot's frame, start from the shifted previous
plan, pick the obstacles that get QP rows, run the SQP's passes (hexguide.planning.mpc.sqp),
certify a hard plan on the exact barriers over the whole horizon or fall back, and report the
plan on the exact problem with the barrier values along it. See docs/mpc.md.
"""

from __future__ import annotations

import functools
import threading
import time
from typing import Any, Callable, Optional, Tuple, TypeVar

import numpy as np
from numpy.typing import NDArray

from ... import _validation as v
from .barrier import barrier, user_positions
from .config import MPCConfig
from .fallback import fallback_plan
from .kinematics import from_frame, limit_inputs, rollout, to_frame
from .solution import MPCSolution
from .solver import OSQPCycle
from .sqp import SQP, CycleProblem

__all__ = ["FCMPC"]


def _finite(value: Any, name: str, shape: Tuple[Optional[int], ...]) -> NDArray[np.float64]:
    """`_validation.real_array` (finite, float64, C-contiguous, of `shape`), short-cut for what a
    robot's loop passes every cycle: an array that already is all of that is returned as it is,
    as real_array would; anything else goes through real_array and its errors."""
    if (
        type(value) is np.ndarray
        and value.dtype == np.float64
        and value.flags.c_contiguous
        and value.ndim == len(shape)
        and all(want is None or want == got for want, got in zip(shape, value.shape))
        and np.isfinite(value).all()
    ):
        return value
    return v.real_array(value, name, shape=shape, allow_nonfinite=False)


# Positions and axes outside _validation's physical ranges are refused before anything reaches
# OSQP, whose workspace a non-finite matrix would leave unusable.
# A compliance velocity beyond this is a fault upstream, not a user's push; in the cost it would
# overflow (v_tgt^2) and poison the QP.
_MAX_SPEED = 1e3

_Method = TypeVar("_Method", bound=Callable[..., Any])


def _serialised(method: _Method) -> _Method:
    """Run a planner method under the planner's lock: OSQP's workspace and the SQP's buffers are
    not re-entrant, so threads sharing one planner take turns."""

    @functools.wraps(method)
    def locked(self: FCMPC, *args: Any, **kwargs: Any) -> Any:
        with self._lock:
            return method(self, *args, **kwargs)

    return locked  # type: ignore[return-value]


def _shifted(plan: NDArray[np.float64]) -> NDArray[np.float64]:
    """A plan moved one step on, its last input repeated."""
    return np.concatenate([plan[1:], plan[-1:]])


class FCMPC:
    """The FC-MPC local planner. One instance per configuration; `solve()` once per cycle.

    Parameters
    ----------
    config : MPCConfig (defaults if None).
    """

    def __init__(self, config: Optional[MPCConfig] = None) -> None:
        if config is None:
            config = MPCConfig()
        if not isinstance(config, MPCConfig):
            raise TypeError(f"config must be an MPCConfig, got {type(config).__name__}")
        self.config = config
        self._lock = threading.RLock()
        self._sqp = SQP(config)
        self._qp = self._sqp.layout
        self.reset()

    @property
    def _solver(self) -> Any:
        """The osqp.OSQP instance of the plain QP."""
        return self._sqp.solver.osqp

    @property
    def _osqp(self) -> OSQPCycle:
        return self._sqp.solver

    @_serialised
    def reset(self) -> None:
        """Forget everything a cycle hands to the next (plan, duals, margins, OSQP's state): the
        next cycle plans exactly as a freshly built planner's first would."""
        self._sqp.reset()
        self._plan: Optional[NDArray[np.float64]] = None
        self._iterate: Optional[NDArray[np.float64]] = None
        self._last_command = np.zeros(3)

    @property
    def last_command(self) -> NDArray[np.float64]:
        """The command returned by the previous cycle (assumed applied); zeros after reset."""
        return self._last_command.copy()

    # ---------------------------------------------------------------- input checks
    def _inputs(
        self,
        state: Any,
        v_tgt: Any,
        reference: Any,
        obstacles: Any,
        cane_angle: Any,
        u_prev: Any,
    ) -> Tuple[Any, ...]:
        cfg = self.config
        z = cfg.horizon
        x0 = _finite(state, "state", (3,))
        if abs(x0[0]) > v.MAX_COORDINATE or abs(x0[1]) > v.MAX_COORDINATE:
            raise ValueError(f"state position must be within {v.MAX_COORDINATE:g} m, got {x0[:2]}")
        vt = _finite(v_tgt, "v_tgt", (3,))
        if np.abs(vt).max() > _MAX_SPEED:
            raise ValueError(f"v_tgt must be within {_MAX_SPEED:g} (m/s, rad/s), got {vt}")
        padded = False
        if reference is None:
            if cfg.gn_on:
                raise ValueError("reference is required when Q or Q_terminal is non-zero (GN on)")
            ref = np.zeros((z + 1, 3))
        else:
            ref = _finite(reference, "reference", (None, 3))
            if ref.shape[0] == 0:
                raise ValueError("reference must have at least one row")
            if ref.shape[0] < z + 1:
                ref = np.concatenate([ref, np.repeat(ref[-1:], z + 1 - ref.shape[0], axis=0)])
                padded = True
            ref = ref[: z + 1]
        if obstacles is None:
            obs = np.zeros((0, z + 1, 5))
        else:
            if isinstance(obstacles, np.ndarray) and obstacles.ndim == 3:
                obs = _finite(obstacles, "obstacles", (None, z + 1, 5))
            else:
                obs = v.real_array(obstacles, "obstacles", allow_nonfinite=False)
            if obs.ndim == 2 and obs.shape[1] == 5:
                obs = np.repeat(obs[:, None, :], z + 1, axis=1)
            if obs.ndim != 3 or obs.shape[1:] != (z + 1, 5):
                raise ValueError(
                    f"obstacles must have shape (m, {z + 1}, 5) (or (m, 5) for static ones), "
                    f"got {obs.shape}"
                )
            if obs.size:
                # every cycle: one pass for the smallest and one for the largest axis
                smallest = float(obs[..., 2:4].min())
                if smallest <= 0.0:
                    raise ValueError("obstacles semi-axes a and b must be > 0")
                low, high = v.AXIS_RANGE
                if smallest < low or float(obs[..., 2:4].max()) > high:
                    raise ValueError(f"obstacles semi-axes must be within [{low:g}, {high:g}] m")
                if np.abs(obs[..., :2]).max() > v.MAX_COORDINATE:
                    raise ValueError(f"obstacles centres must be within {v.MAX_COORDINATE:g} m")
        phi = 0.0 if cane_angle is None else v.finite(cane_angle, "cane_angle")
        if u_prev is None:
            up = self._last_command.copy()
        else:
            up = _finite(u_prev, "u_prev", (3,))
        bound = self._qp.ubound
        up = np.minimum(np.maximum(up, -bound), bound)
        return x0, vt, ref, padded, obs, phi, up

    # ---------------------------------------------------------------- the cycle
    @_serialised
    def solve(
        self,
        state: Any,
        v_tgt: Any,
        reference: Any = None,
        obstacles: Any = None,
        cane_angle: Optional[float] = None,
        u_prev: Any = None,
    ) -> MPCSolution:
        """Plan one cycle.

        Parameters
        ----------
        state : (3,) robot pose `(x, y, theta)`.
        v_tgt : (3,) force-compliance velocity `(vx, vy, wz)` (zeros when the user applies none).
        reference : (n, 3) route reference `x^d_k` for k = 0..Z (row 0 is now); fewer than Z+1
            rows hold the last one, more are ignored; None only when GN is off.
        obstacles : (m, Z+1, 5) predicted ellipses `(cx, cy, a, b, theta)` for k = 0..Z, or (m, 5)
            static ones; None or m = 0 for none.
        cane_angle : measured cane joint angle phi (rad), held over the horizon; None = 0.
        u_prev : (3,) the command applied last; None = the one this planner returned last.

        Returns
        -------
        MPCSolution
        """
        t_start = time.perf_counter()
        cfg = self.config
        z = cfg.horizon
        x0, vt, ref, padded, obs_all, phi, up = self._inputs(
            state, v_tgt, reference, obstacles, cane_angle, u_prev
        )
        # plan in the robot's frame (origin at the robot, x along its heading): the problem is
        # invariant under rigid motions, and OSQP's relative tolerances would otherwise loosen
        # with the distance from the world origin and with the accumulated heading
        origin = x0[:2].copy()
        heading = float(x0[2])
        ch, sh = np.cos(heading), np.sin(heading)
        x0 = np.zeros(3)
        ref = to_frame(ref, origin, heading, ch, sh)
        obs_all = obs_all.copy()
        rel = obs_all[..., :2] - origin
        obs_all[..., 0] = ch * rel[..., 0] + sh * rel[..., 1]
        obs_all[..., 1] = ch * rel[..., 1] - sh * rel[..., 0]
        obs_all[..., 4] -= heading

        # the starting plan: the previous plan shifted by one step (its last input repeated),
        # rolled out exactly from the current state; rest when there is none. After a
        # fallback, the SQP's best uncertified plan of that cycle, shifted, competes with it:
        # a restoration that ran out of passes carries on from where it stopped
        starts = [np.zeros((z, 3)) if self._plan is None else _shifted(self._plan)]
        if self._iterate is not None:
            starts.append(_shifted(self._iterate))
        kept, dropped = self._select(obs_all, x0, starts[0], up, phi)
        problem = CycleProblem(x0, vt, ref, obs_all[kept], phi, up)
        found = self._sqp.run(problem, starts, cold=self._plan is None)
        self._iterate = None

        plan = found.plan
        if plan is not None and not cfg.soft and plan.violation > cfg.cbf_tolerance:
            # a hard-mode plan is certified on the exact barriers over the whole horizon, or not
            # used at all
            self._iterate = plan.inputs
            cause = f"{found.restoration}; elastic restoration: " if found.restoration else ""
            found.reason = (
                f"{cause}the best plan found breaks an exact barrier by {plan.violation:.1e} m "
                f"(tolerance {cfg.cbf_tolerance:.1e} m; OSQP: {found.solver_status})"
            )
            plan = None
        if plan is not None:
            status = "solved_inaccurate" if found.inexact else "solved"
            inputs, states = plan.inputs, plan.states
            found_by = found.found_by
            fallback = False
        else:
            inputs, status = fallback_plan(cfg, self._plan, x0, obs_all, phi, up)
            states = rollout(x0, inputs, cfg.dt)
            found_by = status
            fallback = True
            if not found.reason:
                found.reason = f"no step lowered the exact merit ({found.solver_status})"
        self._plan = inputs.copy()
        self._last_command = inputs[0].copy()
        if plan is not None and not dropped:
            exact = plan  # kept == every obstacle, in order
        else:
            exact = self._sqp.evaluate(CycleProblem(x0, vt, ref, obs_all, phi, up), inputs)
        # both agents' barriers are reported whichever the QP protects
        h_r = exact.h[0] if cfg.agents else barrier(cfg, states, obs_all, False, phi)[0]
        if cfg.agents == 2:
            h_u = exact.h[1]
        else:
            h_u = barrier(cfg, states, obs_all, True, phi, exact.headings)[0]
        users = user_positions(cfg, states, phi, exact.headings)
        if cfg.soft:
            slack_out = exact.slack.copy()
            violation = 0.0
        else:
            slack_out = np.zeros((2, z))
            violation = exact.violation
        states = from_frame(states, origin, heading, ch, sh)
        users = from_frame(users, origin, heading, ch, sh)
        return MPCSolution(
            command=inputs[0].copy(),
            inputs=inputs,
            states=states,
            user=users,
            slack=slack_out,
            h_robot=h_r.reshape(obs_all.shape[0], z + 1),
            h_user=h_u.reshape(obs_all.shape[0], z + 1),
            status=status,
            solver_status=found.solver_status,
            fallback=fallback,
            fallback_reason=found.reason if fallback else "",
            iterations=found.iterations,
            sqp_passes=found.passes,
            solve_time=found.solve_time,
            cycle_time=time.perf_counter() - t_start,
            kept_obstacles=kept,
            dropped_obstacles=dropped,
            reference_padded=padded,
            cost=exact.cost,
            found_by=found_by,
            restoration=found.restoration,
            violation=violation,
            steps=found.accepted,
        )

    def cost(
        self,
        states: NDArray[np.float64],
        inputs: NDArray[np.float64],
        slack: NDArray[np.float64],
        v_tgt: NDArray[np.float64],
        reference: NDArray[np.float64],
        u_prev: NDArray[np.float64],
    ) -> float:
        """The eq. 22 cost of a plan: states (Z+1, 3), inputs (Z, 3), slack (2, Z), each agent's
        slack priced at its kappa."""
        weights = self._sqp.weights
        tracking = weights.tracking(states, inputs, v_tgt, reference, u_prev)
        return tracking + weights.slack(slack[: self.config.agents])

    # ---------------------------------------------------------------- pieces
    def _select(
        self,
        obs: NDArray[np.float64],
        x0: NDArray[np.float64],
        nominal: NDArray[np.float64],
        u_prev: NDArray[np.float64],
        phi: float,
    ) -> Tuple[NDArray[np.int64], int]:
        """At most m_max obstacles: the nearest to the robot and the nearest to the user along
        the nominal plan, taken in turn. Ranking by the smaller of the two barriers instead lets
        one agent's neighbours take every row (a wall of posts beside the robot) and leaves the
        other unprotected, and the kept set then flips between the two from cycle to cycle."""
        count = obs.shape[0]
        if self.config.agents == 0 or count == 0:
            return np.zeros(0, dtype=np.int64), 0
        if count <= self._qp.m:
            return np.arange(count), 0
        if not self._qp.m:
            return np.zeros(0, dtype=np.int64), count
        cfg = self.config
        x_bar = rollout(x0, self._limit(nominal, u_prev), cfg.dt)
        h_r, _ = barrier(cfg, x_bar, obs, False, phi)
        ranks = [np.argsort(h_r.min(axis=1), kind="stable")]
        if cfg.agents == 2:
            h_u, _ = barrier(cfg, x_bar, obs, True, phi)
            ranks.append(np.argsort(h_u.min(axis=1), kind="stable"))
        turns = np.stack(ranks, axis=1).ravel()  # robot's 1st, user's 1st, robot's 2nd, ...
        _, first = np.unique(turns, return_index=True)
        kept = turns[np.sort(first)][: self._qp.m]
        return np.sort(kept).astype(np.int64), count - self._qp.m

    def _limit(
        self, inputs: NDArray[np.float64], u_prev: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return limit_inputs(inputs, u_prev, self._qp.ubound, self._qp.accel, self.config.dt)
