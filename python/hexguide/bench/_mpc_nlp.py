"""The FC-MPC problem written directly as a nonlinear program in CasADi, solved by IPOPT.

An independent reference for hexguide.FCMPC: exact kinematics (eq. 12) as equality constraints
and exact barrier expressions (eqs. 19-20), nothing linearised. The trailer user's heading is a
function of the whole state trajectory here (the trailer equation integrated by RK4 along each
straight hinge segment), where the planner's SQP holds it within each linearisation and its
evaluator uses the equation's closed-form solution. Used by the tests and by `hexguide bench mpc`;
CasADi is a test/benchmark dependency only.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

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
        nd = agents * z if soft else 0
        self.nd = nd
        self.z = z
        u = ca.SX.sym("u", 3, z)
        x = ca.SX.sym("x", 3, z)
        d = ca.SX.sym("d", max(nd, 1)) if nd else ca.SX.zeros(0, 1)
        x0 = ca.SX.sym("x0", 3)
        vt = ca.SX.sym("vt", 3)
        ref = ca.SX.sym("ref", 3, z + 1)
        up = ca.SX.sym("up", 3)
        phi = ca.SX.sym("phi")
        obs = ca.SX.sym("obs", 5 * (z + 1), max(m, 1)) if m else ca.SX.zeros(0, 1)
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
            cost += cfg.kappa_robot * ca.sumsqr(d[:z])
            if agents == 2:
                cost += cfg.kappa_user * ca.sumsqr(d[z:])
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
            # |psi_k - theta_k| <= bound, sharing the user's slack
            for k in range(1, z + 1):
                angle = psis[k] - states[k][2]
                for side in (1.0, -1.0):
                    row = cfg.cane_bound - side * angle
                    if soft:
                        row = row + d[z + k - 1]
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
                hs.append([_cbf(ca, px, py, obs[5 * k : 5 * k + 5, j], ds) for j in range(m)])
            for k in range(z):
                for j in range(m):
                    row = hs[k + 1][j] - (1 - cfg.beta) * hs[k][j]
                    if soft:
                        row = row + d[agent * z + k]
                    g_list.append(row)
                    lbg.append(0.0)
                    ubg.append(np.inf)
        w = ca.vertcat(ca.reshape(u, -1, 1), ca.reshape(x, -1, 1), d)
        p = ca.vertcat(x0, vt, ca.reshape(ref, -1, 1), up, phi, ca.reshape(obs, -1, 1))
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
        n = 6 * z + nd
        self.lbx = np.concatenate([np.tile(-bound, z), np.full(3 * z, -np.inf), np.zeros(nd)])
        self.ubx = np.concatenate([np.tile(bound, z), np.full(3 * z, np.inf), np.full(nd, np.inf)])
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
        obs = np.asarray(obstacles, dtype=float).reshape(self.m, 5 * (z + 1)).T.ravel(order="F")
        return np.concatenate([x0, v_tgt, ref, u_prev, [cane_angle], obs])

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
        """Returns inputs (Z, 3), states x_1..x_Z (Z, 3), slack (nd,), cost, success."""
        from ..planning.mpc import rollout

        z = self.z
        p = self.params(x0, v_tgt, reference, obstacles, u_prev, cane_angle)
        if initial_inputs is None:
            initial_inputs = np.zeros((z, 3))
        xs = rollout(np.asarray(x0, float), initial_inputs, self.config.dt)[1:]
        w0 = np.concatenate(
            [initial_inputs.T.ravel(order="F"), xs.T.ravel(order="F"), np.zeros(self.nd)]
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
        return u, x, w[6 * z :], float(out["f"]), ok
