"""The FC-MPC problem written directly as a nonlinear program in CasADi, solved by IPOPT.

An independent reference for hexguide.FCMPC: exact kinematics (eq. 12) as equality constraints
and exact barrier expressions (eq. 20 with the configuration's clearance), nothing linearised.
The trailer user's heading is a function of the whole state trajectory here (the trailer
equation integrated by RK4 along each straight hinge segment), where the planner's SQP holds it
within each linearisation and its evaluator uses the equation's closed-form solution. Used by the
tests and by `hexguide bench mpc`; CasADi is a test/benchmark dependency only.

The clearances, written independently of hexguide.planning.cbf:

- "paper": eq. 19 in closed form.
- "distance": the Euclidean distance to an ellipse has no closed form, so each barrier value gets
  a decision variable t, the angle of a boundary point q(t) = (a cos t, b sin t) in the ellipse's
  frame, and h = n(t) . (p - q(t)) - d_safe with n(t) the outward unit normal there. For a convex
  set that is the support-function bound: n . p - sigma(n) <= the signed distance of p for every
  unit n, with equality at the nearest boundary point. An equality constraint holds t where
  p - q(t) is normal to the boundary (the bound is stationary in t); started at the best of a
  fine sweep of t, IPOPT keeps t on the nearest point as the plan moves, and if it ever followed
  another stationary point the value would only be lower (conservative), never above the truth.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..planning.cbf import trailer_user_positions
from ..planning.mpc import MPCConfig


def _cbf(ca: Any, px: Any, py: Any, e: Any, d_safe: float) -> Any:
    cx, cy, a, b, th = e[0], e[1], e[2], e[3], e[4]
    rx = px - cx
    ry = py - cy
    xi = ca.cos(th) * rx + ca.sin(th) * ry
    eta = ca.cos(th) * ry - ca.sin(th) * rx
    g = ca.sqrt((xi / a) ** 2 + (eta / b) ** 2)
    rn = ca.sqrt(rx**2 + ry**2)
    return rn * (1 - 1 / g) - d_safe


# how far a moving obstacle's floor row is lifted (m): beyond any barrier value of a horizon
_FLOOR_OFF = 1.0e3

# RK4 sub-steps per hinge segment of the trailer equation; the closed form it approximates is
# matched to ~(travel / cane / 4)^5, far below the solver tolerances
_TRAILER_SUBSTEPS = 4


def _trailer_step(ca: Any, psi: Any, dx: Any, dy: Any, cane: float) -> Any:
    """psi after the hinge moves by (dx, dy) along a straight segment: d psi / d tau =
    (dH . n_psi) / L, n_psi = (-sin psi, cos psi), tau from 0 to 1, by RK4."""

    def rate(p: Any) -> Any:
        return (-dx * ca.sin(p) + dy * ca.cos(p)) / cane

    h = 1.0 / _TRAILER_SUBSTEPS
    for _ in range(_TRAILER_SUBSTEPS):
        k1 = rate(psi)
        k2 = rate(psi + 0.5 * h * k1)
        k3 = rate(psi + 0.5 * h * k2)
        k4 = rate(psi + h * k3)
        psi = psi + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return psi


def _support(ca: Any, px: Any, py: Any, e: Any, t: Any, d_safe: float) -> Tuple[Any, Any]:
    """(h at the boundary point of angle t, the normality residual) for the distance barrier."""
    cx, cy, a, b, th = e[0], e[1], e[2], e[3], e[4]
    rx = px - cx
    ry = py - cy
    u = ca.cos(th) * rx + ca.sin(th) * ry
    v = ca.cos(th) * ry - ca.sin(th) * rx
    ct = ca.cos(t)
    st = ca.sin(t)
    norm = ca.sqrt((b * ct) ** 2 + (a * st) ** 2)
    h = (b * u * ct + a * v * st - a * b) / norm - d_safe
    # (p - q(t)) . q'(t), scaled by the point's distance so that far obstacles weigh alike
    tangent = -a * u * st + b * v * ct + (a * a - b * b) * st * ct
    residual = tangent / (a * (ca.sqrt(u * u + v * v + a * a)))
    return h, residual


def _nearest_angles(points: NDArray[np.float64], ellipses: NDArray[np.float64]) -> Any:
    """The angle t of the boundary point of each ellipse (..., 5) that maximises the support
    bound for each point (..., 2), from a sweep of 720 angles: IPOPT's starting t."""
    t = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    cx, cy, a, b, th = (ellipses[..., i, None] for i in range(5))
    rx = points[..., 0, None] - cx
    ry = points[..., 1, None] - cy
    u = np.cos(th) * rx + np.sin(th) * ry
    v = np.cos(th) * ry - np.sin(th) * rx
    ct, st = np.cos(t), np.sin(t)
    h = (b * u * ct + a * v * st - a * b) / np.sqrt((b * ct) ** 2 + (a * st) ** 2)
    return t[np.argmax(h, axis=-1)]


class IpoptMPC:
    """IPOPT on the exact FC-MPC NLP for `m` obstacles (all of them get constraints)."""

    def __init__(self, config: MPCConfig, m: int, tol: float = 1e-8, max_iter: int = 500) -> None:
        import casadi as ca

        self.config = config
        self.m = m
        cfg = config
        z = cfg.horizon
        agents = cfg.agents if m > 0 or cfg.cane_rows else 0
        soft = cfg.cbf_constraint == "soft" and agents > 0
        kinds = cfg.slack_kinds if soft else 1
        nd = agents * z * kinds if soft else 0
        self.nd = nd
        self.kinds = kinds
        self.z = z
        self.agents = agents
        # the boundary angles of the distance barrier: one per agent, step k = 0..Z and obstacle
        nt = agents * (z + 1) * m if cfg.barrier == "distance" else 0
        self.nt = nt
        u = ca.SX.sym("u", 3, z)
        x = ca.SX.sym("x", 3, z)
        d = ca.SX.sym("d", max(nd, 1)) if nd else ca.SX.zeros(0, 1)
        angles = ca.SX.sym("t", nt) if nt else ca.SX.zeros(0, 1)
        x0 = ca.SX.sym("x0", 3)
        vt = ca.SX.sym("vt", 3)
        ref = ca.SX.sym("ref", 3, z + 1)
        up = ca.SX.sym("up", 3)
        phi = ca.SX.sym("phi")
        obs = ca.SX.sym("obs", 5 * (z + 1), max(m, 1)) if m else ca.SX.zeros(0, 1)
        # 1 for an obstacle whose rows take the static slack, 0 for the moving one's
        static = ca.SX.sym("static", m) if m else ca.SX.zeros(0, 1)
        # 1 for an obstacle with contact floor rows
        floored = ca.SX.sym("floored", m) if m else ca.SX.zeros(0, 1)
        qm = ca.DM(np.asarray(cfg.Q))
        qt = ca.DM(np.asarray(cfg.Q_terminal))
        rm = ca.DM(np.asarray(cfg.R))
        sm = ca.DM(np.asarray(cfg.S))
        states = [x0] + [x[:, k] for k in range(z)]
        cost = 0
        g_list = []
        lbg = []
        ubg = []
        prev = up
        for k in range(z):
            uk = u[:, k]
            e = states[k + 1] - ref[:, k + 1]
            cost += ca.mtimes([e.T, qt if k == z - 1 else qm, e])
            f = uk - cfg.mu**k * vt
            cost += ca.mtimes([f.T, rm, f])
            du = uk - prev
            cost += ca.mtimes([du.T, sm, du])
            prev = uk
            th = states[k][2]
            nxt = states[k] + cfg.dt * ca.vertcat(
                ca.cos(th) * uk[0] - ca.sin(th) * uk[1],
                ca.sin(th) * uk[0] + ca.cos(th) * uk[1],
                uk[2],
            )
            g_list.append(states[k + 1] - nxt)
            lbg += [0.0] * 3
            ubg += [0.0] * 3
        accel = cfg.accel_bounds()
        if accel is not None:
            prev = up
            for k in range(z):
                g_list.append(u[:, k] - prev)
                prev = u[:, k]
                lbg += list(-accel * cfg.dt)
                ubg += list(accel * cfg.dt)
        if soft:
            for block, weight in enumerate(cfg.slack_weights()[: agents * kinds]):
                cost += weight * ca.sumsqr(d[block * z : (block + 1) * z])
        # the user's position along the trajectory, by the configured user model
        user_points = []
        if cfg.trailer:
            o = cfg.hinge_offset
            hinges = [(st[0] - o * ca.cos(st[2]), st[1] - o * ca.sin(st[2])) for st in states]
            psis = [states[0][2] + phi]
            for k in range(z):
                dx = hinges[k + 1][0] - hinges[k][0]
                dy = hinges[k + 1][1] - hinges[k][1]
                psis.append(_trailer_step(ca, psis[k], dx, dy, cfg.cane_length))
            for k in range(z + 1):
                user_points.append(
                    (
                        hinges[k][0] - cfg.cane_length * ca.cos(psis[k]),
                        hinges[k][1] - cfg.cane_length * ca.sin(psis[k]),
                    )
                )
        else:
            for st in states:
                user_points.append(
                    (st[0] - cfg.s * ca.cos(st[2] + phi), st[1] - cfg.s * ca.sin(st[2] + phi))
                )
        if cfg.cane_rows:
            # |psi_k - theta_k| <= bound, sharing the user's slack (with two kinds, the static
            # one: the cane's fold is geometry, as a wall is)
            cane_block = (agents + 1) if kinds == 2 else 1
            for k in range(1, z + 1):
                angle = psis[k] - states[k][2]
                for side in (1.0, -1.0):
                    row = cfg.cane_bound - side * angle
                    if soft:
                        row = row + d[cane_block * z + k - 1]
                    g_list.append(row)
                    lbg.append(0.0)
                    ubg.append(np.inf)
        for agent in range(agents):
            ds = cfg.d_safe_robot if agent == 0 else cfg.d_safe_user
            hs = []
            for k in range(z + 1):
                st = states[k]
                if agent == 0:
                    px, py = st[0], st[1]
                else:
                    px, py = user_points[k]
                row = []
                for j in range(m):
                    e = obs[5 * k : 5 * k + 5, j]
                    if nt:
                        h, residual = _support(
                            ca, px, py, e, angles[(agent * (z + 1) + k) * m + j], ds
                        )
                        g_list.append(residual)
                        lbg.append(0.0)
                        ubg.append(0.0)
                        row.append(h)
                    else:
                        row.append(_cbf(ca, px, py, e, ds))
                hs.append(row)
            if cfg.floor_rows:
                # the contact floor, hard: h_{k+1} >= -depth on the floored obstacles (another
                # one's row is lifted clear of its bound)
                depth = cfg.floor_depths()[agent]
                for k in range(z):
                    for j in range(m):
                        g_list.append(hs[k + 1][j] + depth + (1 - floored[j]) * _FLOOR_OFF)
                        lbg.append(0.0)
                        ubg.append(np.inf)
            for k in range(z):
                for j in range(m):
                    row = hs[k + 1][j] - (1 - cfg.beta) * hs[k][j]
                    if soft and kinds == 2:
                        moving = d[agent * z + k]
                        row = (
                            row + (1 - static[j]) * moving + static[j] * d[(agents + agent) * z + k]
                        )
                    elif soft:
                        row = row + d[agent * z + k]
                    g_list.append(row)
                    lbg.append(0.0)
                    ubg.append(np.inf)
        w = ca.vertcat(ca.reshape(u, -1, 1), ca.reshape(x, -1, 1), d, angles)
        p = ca.vertcat(
            x0, vt, ca.reshape(ref, -1, 1), up, phi, ca.reshape(obs, -1, 1), static, floored
        )
        nlp = {"x": w, "f": cost, "g": ca.vertcat(*g_list), "p": p}
        opts = {
            "print_time": False,
            "ipopt": {
                "print_level": 0,
                "tol": tol,
                "constr_viol_tol": 1e-9,
                "max_iter": max_iter,
                "sb": "yes",
            },
        }
        self._solver = ca.nlpsol("fcmpc", "ipopt", nlp, opts)
        self._warm = ca.nlpsol(
            "fcmpc_warm",
            "ipopt",
            nlp,
            {
                "print_time": False,
                "ipopt": {
                    "print_level": 0,
                    "tol": tol,
                    "max_iter": max_iter,
                    "sb": "yes",
                    "warm_start_init_point": "yes",
                    "warm_start_bound_push": 1e-6,
                    "warm_start_mult_bound_push": 1e-6,
                    "mu_init": 1e-4,
                },
            },
        )
        bound = cfg.input_bounds()
        n = 6 * z + nd + nt
        free = np.full(3 * z + nt, np.inf)
        self.lbx = np.concatenate([np.tile(-bound, z), -free[: 3 * z], np.zeros(nd), -free[:nt]])
        self.ubx = np.concatenate(
            [np.tile(bound, z), free[: 3 * z], np.full(nd, np.inf), free[:nt]]
        )
        self.lbg = np.asarray(lbg, dtype=float)
        self.ubg = np.asarray(ubg, dtype=float)
        self.n = n
        self._last: Optional[Dict[str, NDArray[np.float64]]] = None

    def params(
        self,
        x0: NDArray[np.float64],
        v_tgt: NDArray[np.float64],
        reference: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        u_prev: NDArray[np.float64],
        cane_angle: float = 0.0,
    ) -> NDArray[np.float64]:
        z = self.z
        # reference columns in casadi's column-major reshape: (3, Z+1) -> per k
        ref = np.asarray(reference, dtype=float)[: z + 1].T.ravel(order="F")
        ellipses = np.asarray(obstacles, dtype=float).reshape(self.m, z + 1, 5)
        obs = ellipses.reshape(self.m, 5 * (z + 1)).T.ravel(order="F")
        static = self.config.static_obstacles(ellipses).astype(float)
        floored = self.config.floor_obstacles(ellipses, np.asarray(x0)[:2]).astype(float)
        return np.concatenate([x0, v_tgt, ref, u_prev, [cane_angle], obs, static, floored])

    def _angles(
        self, states: NDArray[np.float64], obstacles: Any, cane_angle: float
    ) -> NDArray[np.float64]:
        """Starting boundary angles of the distance barrier along the starting states."""
        if not self.nt:
            return np.zeros(0)
        cfg = self.config
        obs = np.asarray(obstacles, dtype=float).reshape(self.m, self.z + 1, 5)
        points = [states[:, :2]]
        if self.agents == 2:
            if cfg.trailer:
                # only the starting guess of the angles: the NLP's own trailer sets the barrier
                users, _ = trailer_user_positions(
                    states, cfg.hinge_offset, cfg.cane_length, cane_angle
                )
                points.append(users)
            else:
                heading = states[:, 2] + cane_angle
                points.append(points[0] - cfg.s * np.stack([np.cos(heading), np.sin(heading)], 1))
        # (agent, k, j) in the order of the NLP's angle variables
        return np.concatenate(
            [_nearest_angles(p[:, None, :], obs.transpose(1, 0, 2)).ravel() for p in points]
        )

    def solve(
        self,
        x0: NDArray[np.float64],
        v_tgt: NDArray[np.float64],
        reference: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        u_prev: NDArray[np.float64],
        cane_angle: float = 0.0,
        initial_inputs: Optional[NDArray[np.float64]] = None,
        warm: bool = False,
    ) -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float, bool]:
        """Returns inputs (Z, 3), states x_1..x_Z (Z, 3), slack (nd,) (block by block, as the
        planner's QP orders them), cost, success."""
        from ..planning.mpc import rollout

        z = self.z
        p = self.params(x0, v_tgt, reference, obstacles, u_prev, cane_angle)
        if initial_inputs is None:
            initial_inputs = np.zeros((z, 3))
        states = rollout(np.asarray(x0, float), initial_inputs, self.config.dt)
        xs = states[1:]
        w0 = np.concatenate(
            [
                initial_inputs.T.ravel(order="F"),
                xs.T.ravel(order="F"),
                np.zeros(self.nd),
                self._angles(states, obstacles, cane_angle),
            ]
        )
        args: Dict[str, Any] = dict(
            x0=w0, p=p, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg
        )
        solver = self._solver
        if warm and self._last is not None:
            args["lam_x0"] = self._last["lam_x"]
            args["lam_g0"] = self._last["lam_g"]
            solver = self._warm
        out = solver(**args)
        ok = bool(solver.stats()["success"])
        w = np.asarray(out["x"]).ravel()
        self._last = {
            "lam_x": np.asarray(out["lam_x"]).ravel(),
            "lam_g": np.asarray(out["lam_g"]).ravel(),
        }
        u = w[: 3 * z].reshape(z, 3)
        x = w[3 * z : 6 * z].reshape(z, 3)
        return u, x, w[6 * z : 6 * z + self.nd], float(out["f"]), ok
