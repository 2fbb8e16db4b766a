"""The FC-MPC planner: one QP per SQP pass, solved by OSQP, with a safe fallback (eqs. 12-23).

Each cycle: check the input, move it into the robot's frame, roll the shifted previous plan out
exactly as the linearisation point, pick the obstacles that get QP rows, write the cycle's numbers
into the fixed layout, solve warm-started, clip and roll the result out exactly, and report it
with the barrier values along it. See docs/mpc.md.
"""

from __future__ import annotations

import time
from typing import Any, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ... import _validation as v
from .barrier import barrier
from .config import MPCConfig
from .fallback import fallback_plan
from .kinematics import from_frame, limit_inputs, rollout, to_frame, wrap
from .layout import QPLayout
from .solution import MPCSolution
from .solver import INEXACT, SOLVED, OSQPCycle

__all__ = ["FCMPC"]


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
        self._qp = QPLayout(config)
        self._osqp = OSQPCycle(config, self._qp)
        self.reset()

    @property
    def _solver(self) -> Any:
        """The osqp.OSQP instance, set up once in the constructor."""
        return self._osqp.osqp

    def reset(self) -> None:
        """Forget the previous plan (the next cycle starts from rest, cold)."""
        self._plan: Optional[NDArray[np.float64]] = None
        self._plan_slack = np.zeros(max(self._qp.nd, 0))
        self._last_y: Optional[NDArray[np.float64]] = None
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
        x0 = v.real_array(state, "state", shape=(3,), allow_nonfinite=False)
        vt = v.real_array(v_tgt, "v_tgt", shape=(3,), allow_nonfinite=False)
        padded = False
        if reference is None:
            if cfg.gn_on:
                raise ValueError("reference is required when Q or Q_terminal is non-zero (GN on)")
            ref = np.zeros((z + 1, 3))
        else:
            ref = v.real_array(reference, "reference", shape=(None, 3), allow_nonfinite=False)
            if ref.shape[0] == 0:
                raise ValueError("reference must have at least one row")
            if ref.shape[0] < z + 1:
                ref = np.concatenate([ref, np.repeat(ref[-1:], z + 1 - ref.shape[0], axis=0)])
                padded = True
            ref = ref[: z + 1]
        if obstacles is None:
            obs = np.zeros((0, z + 1, 5))
        else:
            obs = v.real_array(obstacles, "obstacles", allow_nonfinite=False)
            if obs.ndim == 2 and obs.shape[1] == 5:
                obs = np.repeat(obs[:, None, :], z + 1, axis=1)
            if obs.ndim != 3 or obs.shape[1:] != (z + 1, 5):
                raise ValueError(
                    f"obstacles must have shape (m, {z + 1}, 5) (or (m, 5) for static ones), "
                    f"got {obs.shape}"
                )
            if np.any(obs[..., 2] <= 0) or np.any(obs[..., 3] <= 0):
                raise ValueError("obstacles semi-axes a and b must be > 0")
        phi = 0.0 if cane_angle is None else v.finite(cane_angle, "cane_angle")
        if u_prev is None:
            up = self._last_command.copy()
        else:
            up = v.real_array(u_prev, "u_prev", shape=(3,), allow_nonfinite=False)
        up = np.clip(up, -self._qp.ubound, self._qp.ubound)
        return x0, vt, ref, padded, obs, phi, up

    # ---------------------------------------------------------------- the cycle
    # ---------------------------------------------------------------- the cycle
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

        # nominal: shifted previous plan rolled out from the current state
        if self._plan is None:
            u_bar = np.zeros((z, 3))
            d_bar = np.zeros(self._qp.nd)
        else:
            u_bar = np.concatenate([self._plan[1:], self._plan[-1:]])
            d_bar = self._shift_slack(self._plan_slack)
        x_bar = rollout(x0, u_bar, cfg.dt)

        # obstacle selection
        kept, dropped = self._select(obs_all, x_bar, phi)
        obs = obs_all[kept]

        iterations = 0
        solve_time = 0.0
        passes = 0
        result_u: Optional[NDArray[np.float64]] = None
        result_d = d_bar
        solver_status = ""
        reason = ""
        y_warm = self._last_y[self._qp.row_shift] if self._last_y is not None else None
        for _ in range(cfg.sqp_passes):
            passes += 1
            qp = self._qp
            ax = qp.assemble(x0, x_bar, u_bar, vt, ref, obs, phi, up)
            self._osqp.update(qp.q, qp.lower, qp.upper, ax)
            x_warm = self._qp.x_warm
            x_warm[: 3 * z] = u_bar.ravel()
            x_warm[3 * z : 6 * z] = x_bar[1:].ravel()
            x_warm[6 * z :] = d_bar
            info, x_sol, y_sol = self._osqp.solve(x_warm, y_warm)
            iterations += int(info.iter)
            solve_time += float(info.solve_time)
            solver_status = str(info.status)
            ok = info.status_val == SOLVED
            if not ok and info.status_val in INEXACT:
                # an inexact or capped ADMM iterate is used only when it meets every row to
                # within the residual (it is then clipped and rolled out exactly below)
                ok = info.prim_res <= cfg.osqp_accept_residual
                verdict = "accepted" if ok else "rejected"
                solver_status = f"{solver_status} ({verdict}, residual {info.prim_res:.1e})"
            if ok and x_sol is not None and np.isfinite(x_sol).all():
                u_new = x_sol[: 3 * z].reshape(z, 3)
                step = float(np.abs(u_new - u_bar).max()) if z else 0.0
                u_bar = self._limit(u_new, up)
                x_bar = rollout(x0, u_bar, cfg.dt)
                d_bar = np.maximum(x_sol[6 * z :], 0.0)
                y_warm = y_sol
                result_u, result_d = u_bar, d_bar
                if step <= cfg.sqp_tol:
                    break
            else:
                reason = "OSQP returned a non-finite solution" if ok else f"OSQP: {solver_status}"
                if passes > 1 and result_u is not None:
                    reason = ""  # keep the previous pass's accepted solution
                break

        if result_u is not None:
            status = "solved" if solver_status == "solved" else "solved_inaccurate"
            inputs = result_u
            slack = result_d
            self._last_y = y_warm
            fallback = False
        else:
            inputs, status = fallback_plan(cfg, self._plan, x0, obs_all, phi, up)
            slack = np.zeros(self._qp.nd)
            self._last_y = None
            fallback = True

        states = (
            x_bar if (result_u is not None and inputs is u_bar) else rollout(x0, inputs, cfg.dt)
        )
        self._plan = inputs.copy()
        self._plan_slack = slack.copy()
        self._last_command = inputs[0].copy()
        h_r, _ = barrier(states, obs_all, cfg.d_safe_robot, False, cfg.s, phi)
        h_u, _ = barrier(states, obs_all, cfg.d_safe_user, True, cfg.s, phi)
        users = states[:, :2] - cfg.s * np.stack(
            [np.cos(states[:, 2] + phi), np.sin(states[:, 2] + phi)], axis=1
        )
        slack_out = np.zeros((2, z))
        if self._qp.nd:
            slack_out[: self._qp.nd // z] = slack.reshape(-1, z)
        cost = self.cost(states, inputs, slack_out, vt, ref, up)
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
            solver_status=solver_status,
            fallback=fallback,
            fallback_reason=reason,
            iterations=iterations,
            sqp_passes=passes,
            solve_time=solve_time,
            cycle_time=time.perf_counter() - t_start,
            kept_obstacles=kept,
            dropped_obstacles=dropped,
            reference_padded=padded,
            cost=cost,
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
        """The eq. 22 cost of a plan: states (Z+1, 3), inputs (Z, 3), slack (2, Z)."""
        cfg = self.config
        err = states[1:] - reference[1:]
        err[:, 2] = wrap(err[:, 2])
        fc = inputs - self._qp.mu_pow[:, None] * v_tgt[None, :]
        du = np.empty_like(inputs)
        du[0] = inputs[0] - u_prev
        np.subtract(inputs[1:], inputs[:-1], out=du[1:])
        total = float(((err[:-1] @ self._qp.qm) * err[:-1]).sum()) + float(
            err[-1] @ self._qp.qt @ err[-1]
        )
        total += float(((fc @ self._qp.rm) * fc).sum()) + float(((du @ self._qp.sm) * du).sum())
        if self.config.soft:
            total += cfg.kappa_robot * float(slack[0] @ slack[0])
            if cfg.agents == 2:
                total += cfg.kappa_user * float(slack[1] @ slack[1])
        return total

    # ---------------------------------------------------------------- pieces
    def _shift_slack(self, slack: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self._qp.nd:
            return slack
        z = self.config.horizon
        d = slack.reshape(-1, z)
        return np.concatenate([d[:, 1:], d[:, -1:]], axis=1).ravel()

    def _select(
        self, obs: NDArray[np.float64], x_bar: NDArray[np.float64], phi: float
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
        h_r, _ = barrier(x_bar, obs, cfg.d_safe_robot, False, cfg.s, phi)
        ranks = [np.argsort(h_r.min(axis=1), kind="stable")]
        if cfg.agents == 2:
            h_u, _ = barrier(x_bar, obs, cfg.d_safe_user, True, cfg.s, phi)
            ranks.append(np.argsort(h_u.min(axis=1), kind="stable"))
        turns = np.stack(ranks, axis=1).ravel()  # robot's 1st, user's 1st, robot's 2nd, ...
        _, first = np.unique(turns, return_index=True)
        kept = turns[np.sort(first)][: self._qp.m]
        return np.sort(kept).astype(np.int64), count - self._qp.m

    def _limit(
        self, inputs: NDArray[np.float64], u_prev: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return limit_inputs(inputs, u_prev, self._qp.ubound, self._qp.accel, self.config.dt)
