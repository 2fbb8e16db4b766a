"""The layout of the FC-MPC QP: variables, constraint rows, the fixed sparsity pattern sized for
`m_max` obstacles and the maps from each block to its value slots, and the per-cycle assembly
that writes new numbers into them.

Variables `z = (u_0..u_{Z-1}, x_1..x_Z, psi_1..psi_Z, delta)`, the user's headings psi only for
the coupled trailer (`MPCConfig.heading_variables`): there the trailer equation is linearised
with the robot's motion, so that the QP sees how each step of the robot swings the user behind
it. Rows, in order: dynamics (equalities), the trailer's rows (equalities, with the headings),
the headings' trust region (`|psi_k - psi_bar_k| <= heading_step_max`), input bounds,
acceleration bounds (if set), slack >= 0 (soft mode), cane angle rows (`theta_k - psi_k +
delta_2,k >= -bound` and `psi_k - theta_k + delta_2,k >= -bound` on the branch of the nominal
plan, with psi_k a variable or held, sharing the user's slack), CBF rows ordered (agent,
obstacle, k), then (soft mode with a `contact_floor`) the contact floor's rows in the same order:
`h_{k+1} >= -depth` linearised, on the obstacles `MPCConfig.floor_obstacles` picks (-inf on the
others), without slack.
Where the plan the pass linearises about is below the floor, the row asks only that the step
go no deeper (along the row's gradient) than that plan: the plan itself meets every row of the
QP it is linearised about, so the floor never makes the QP infeasible.

The soft slack `delta` has, per agent and step, one entry for the moving obstacles and (with
`slack_classes="static_moving"`) one for the static ones: the agents' moving slacks first, then
their static ones. Every CBF row has a column on both; each cycle writes its obstacle's kind.

The *elastic* layout of a hard-mode configuration has the soft layout's slack, one per agent and
step, priced linearly (`elastic_weight` per metre, an exact l1 penalty) instead of quadratically:
it is the QP of the feasibility restoration (docs/mpc.md).
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .barrier import barrier, cane_rows, cbf_rows, trailer_rows
from .config import MPCConfig
from .kinematics import wrap
from .solver import OSQP_INF

__all__ = ["ELASTIC_CURVATURE", "QPLayout"]

ELASTIC_CURVATURE = 1e-2
# the QP's price per metre below the contact floor where its plan already is (the gradient of
# an l1 penalty, without slack): enough to point the step back up, which the merit's price then
# checks; 1e4 and more left ADMM at its iteration cap with a walker running into the robot
CLIMB_WEIGHT = 1e3


def as_slice(slots: NDArray[np.int64]) -> slice:
    """The slice equal to a block of consecutive slots (as `Pattern.add` hands them out)."""
    flat = slots.ravel()
    if flat.size == 0:
        return slice(0, 0)
    start = int(flat[0])
    if not np.array_equal(flat, np.arange(start, start + flat.size)):
        raise RuntimeError("pattern block is not contiguous")
    return slice(start, start + flat.size)


class Pattern:
    """COO slots of a sparse matrix collected block by block, and the map into CSC order."""

    def __init__(self, shape: Tuple[int, int]) -> None:
        self.shape = shape
        self.rows: List[NDArray[np.int64]] = []
        self.cols: List[NDArray[np.int64]] = []
        self.count = 0

    def add(self, rows: Any, cols: Any) -> NDArray[np.int64]:
        rows, cols = np.broadcast_arrays(np.asarray(rows, dtype=np.int64), np.asarray(cols))
        slots = self.count + np.arange(rows.size, dtype=np.int64).reshape(rows.shape)
        self.rows.append(rows.ravel())
        self.cols.append(np.asarray(cols, dtype=np.int64).ravel())
        self.count += rows.size
        return slots

    def finish(self) -> Tuple[sp.csc_matrix, NDArray[np.int64]]:
        rows = np.concatenate(self.rows) if self.rows else np.zeros(0, dtype=np.int64)
        cols = np.concatenate(self.cols) if self.cols else np.zeros(0, dtype=np.int64)
        ids = np.arange(1, self.count + 1, dtype=np.float64)
        matrix = sp.csc_matrix((ids, (rows, cols)), shape=self.shape)
        matrix.sort_indices()
        if matrix.nnz != self.count:
            raise RuntimeError("duplicate entries in the constraint pattern")
        order = (matrix.data - 1).astype(np.int64)  # CSC position -> COO slot
        matrix.data = np.ones(self.count)
        return matrix, order


class QPLayout:
    """Everything about the QP that is fixed for a configuration, and the vectors it updates."""

    def __init__(self, config: MPCConfig, elastic: bool = False) -> None:
        self.config = config
        cfg = config
        z = cfg.horizon
        n_agents = cfg.agents
        m = cfg.m_max if n_agents else 0
        self.elastic = elastic and n_agents > 0 and not cfg.soft
        # soft mode: per agent and step one slack per kind (static, moving obstacles); the
        # elastic restoration: one per agent and step
        self.kinds = cfg.slack_kinds if cfg.soft else 1
        nd = n_agents * z * self.kinds if cfg.soft else (n_agents * z if self.elastic else 0)
        n_psi = z if cfg.heading_variables else 0
        self.floor = cfg.floor_rows and not self.elastic and m > 0
        self.nu, self.nx, self.n_psi, self.nd = 3 * z, 3 * z, n_psi, nd
        n = 6 * z + n_psi + nd
        self.n = n
        ox = 3 * z  # offset of x_1
        op = 6 * z  # offset of psi_1
        od = op + n_psi
        self.op, self.od = op, od
        accel = cfg.accel_bounds()
        self.accel = accel
        self.ubound = cfg.input_bounds()
        ks = np.arange(z)

        # rows
        r_dyn = 0
        r_trl = r_dyn + 3 * z
        r_hdg = r_trl + n_psi
        r_ub = r_hdg + n_psi
        r_acc = r_ub + 3 * z
        n_acc = 3 * z if accel is not None else 0
        r_slk = r_acc + n_acc
        r_cane = r_slk + nd
        n_cane = 2 * z if cfg.cane_rows else 0
        r_cbf = r_cane + n_cane
        n_cbf = n_agents * m * z
        r_flr = r_cbf + n_cbf
        n_rows = r_flr + (n_cbf if self.floor else 0)
        self.rows = dict(
            dyn=r_dyn,
            trl=r_trl,
            hdg=r_hdg,
            ub=r_ub,
            acc=r_acc,
            slk=r_slk,
            cane=r_cane,
            cbf=r_cbf,
            flr=r_flr,
            n=n_rows,
        )
        self.n_cane = n_cane
        self.m = m
        pat = Pattern((n_rows, n))

        # dynamics: x_{k+1} - A_k x_k - B_k u_k = c_k (x_0 is data)
        dyn_row = r_dyn + 3 * ks[:, None] + np.arange(3)[None, :]  # (z, 3)
        self.s_xnext = pat.add(dyn_row, ox + 3 * ks[:, None] + np.arange(3)[None, :])
        k1 = ks[1:]
        self.s_xprev = pat.add(
            r_dyn + 3 * k1[:, None] + np.arange(3)[None, :],
            ox + 3 * (k1[:, None] - 1) + np.arange(3)[None, :],
        )
        self.s_xth = pat.add(
            r_dyn + 3 * k1[:, None] + np.arange(2)[None, :], ox + 3 * (k1[:, None] - 1) + 2
        )  # (z-1, 2)
        b_rows = np.array([0, 0, 1, 1, 2])
        b_cols = np.array([0, 1, 0, 1, 2])
        self.s_b = pat.add(
            r_dyn + 3 * ks[:, None] + b_rows[None, :], 3 * ks[:, None] + b_cols[None, :]
        )  # (z, 5)

        # trailer: psi_{k+1} + N_k x_{k+1} + P_k (x_k, psi_k) = rhs_k (x_0, psi_0 are data)
        if n_psi:
            self.s_trl_psi = pat.add(r_trl + ks, op + ks)
            self.s_trl_next = pat.add(
                r_trl + ks[:, None], ox + 3 * ks[:, None] + np.arange(3)[None, :]
            )
            prev_cols = np.concatenate(
                [ox + 3 * (k1[:, None] - 1) + np.arange(3)[None, :], op + k1[:, None] - 1], axis=1
            )
            self.s_trl_prev = pat.add(r_trl + k1[:, None], prev_cols)
            # the trust region: the trailer is the most nonlinear part of the model (its heading
            # response compounds along the horizon), so a QP may move the headings only so far
            # from where they were linearised; the next pass re-linearises
            self.s_hdg = pat.add(r_hdg + ks, op + ks)

        # input bounds
        self.s_ub = pat.add(r_ub + np.arange(3 * z), np.arange(3 * z))
        # acceleration bounds: u_k - u_{k-1}
        if accel is not None:
            self.s_acc_cur = pat.add(r_acc + np.arange(3 * z), np.arange(3 * z))
            self.s_acc_prev = pat.add(r_acc + np.arange(3, 3 * z), np.arange(3 * z - 3))
        # slack >= 0
        if nd:
            self.s_slk = pat.add(r_slk + np.arange(nd), od + np.arange(nd))

        # cane angle rows on theta_k - psi_k, k = 1..Z, with the user's slack
        if n_cane:
            cane_row = r_cane + np.arange(2 * z).reshape(2, z)
            self.s_cane = pat.add(cane_row, np.broadcast_to(ox + 3 * ks + 2, (2, z)))
            if n_psi:
                self.s_cane_psi = pat.add(cane_row, np.broadcast_to(op + ks, (2, z)))
            if nd:
                # the user's slack; of two kinds, the static one: the cane's fold is geometry
                block = n_agents + 1 if self.kinds == 2 else 1
                self.s_cane_slack = pat.add(cane_row, np.broadcast_to(od + block * z + ks, (2, z)))

        # CBF rows, ordered (agent, obstacle, k)
        self.cbf_slots: List[Dict[str, NDArray[np.int64]]] = []
        for agent in range(n_agents):
            # the robot's rows on (x, y), the user's on (x, y, theta) and psi when it is a variable
            base = r_cbf + agent * m * z
            rows = base + np.arange(m)[:, None] * z + ks[None, :]  # (m, z)
            cols = self._next_columns(agent, ox, op, ks)
            width = cols.shape[1]
            slots = {
                "next": pat.add(rows[:, :, None], np.broadcast_to(cols, (m, z, width))),
                "prev": pat.add(
                    rows[:, 1:, None],
                    np.broadcast_to(cols[:-1], (m, z - 1, width)),
                ),
            }
            if nd:
                slots["slack"] = pat.add(
                    rows, np.broadcast_to(od + agent * z + ks[None, :], (m, z))
                )
                if self.kinds == 2:
                    # every row has both kinds' columns; the cycle's obstacle picks one
                    slots["slack_static"] = pat.add(
                        rows, np.broadcast_to(od + (n_agents + agent) * z + ks[None, :], (m, z))
                    )
            self.cbf_slots.append(slots)

        # the contact floor: the CBF rows' x_{k+1} coefficients again, nothing else
        self.floor_slots: List[NDArray[np.int64]] = []
        if self.floor:
            for agent in range(n_agents):
                width = self.cbf_slots[agent]["next"].shape[2]
                cols = self._next_columns(agent, ox, op, ks)
                rows = r_flr + agent * m * z + np.arange(m)[:, None] * z + ks[None, :]
                self.floor_slots.append(
                    pat.add(rows[:, :, None], np.broadcast_to(cols, (m, z, width)))
                )

        # every block got consecutive slots: per-cycle writes are slice copies, not scatters
        self.sl_b = as_slice(self.s_b)
        self.sl_xth = as_slice(self.s_xth)
        if n_psi:
            self.sl_trl = (as_slice(self.s_trl_next), as_slice(self.s_trl_prev))
        self.sl_cbf = [(as_slice(c["next"]), as_slice(c["prev"])) for c in self.cbf_slots]
        self.sl_floor = [as_slice(slots) for slots in self.floor_slots]
        a_pattern, self.a_order = pat.finish()
        self.a_values = np.zeros(pat.count)
        # constant entries
        self.a_values[self.s_xnext] = 1.0
        self.a_values[self.s_xprev] = -1.0
        self.a_values[self.s_ub] = 1.0
        if accel is not None:
            self.a_values[self.s_acc_cur] = 1.0
            self.a_values[self.s_acc_prev] = -1.0
        if nd:
            self.a_values[self.s_slk] = 1.0
            for slots in self.cbf_slots:
                self.a_values[slots["slack"]] = 1.0
        if n_psi:
            self.a_values[self.s_trl_psi] = 1.0
            self.a_values[self.s_hdg] = 1.0
        if n_cane:
            self.a_values[self.s_cane[0]] = 1.0
            self.a_values[self.s_cane[1]] = -1.0
            if n_psi:
                self.a_values[self.s_cane_psi[0]] = -1.0
                self.a_values[self.s_cane_psi[1]] = 1.0
            if nd:
                self.a_values[self.s_cane_slack] = 1.0

        # bounds (constant parts)
        self.lower = np.zeros(n_rows)
        self.upper = np.zeros(n_rows)
        ub = np.tile(cfg.input_bounds(), z)
        self.lower[r_ub : r_ub + 3 * z] = -ub
        self.upper[r_ub : r_ub + 3 * z] = ub
        if accel is not None:
            step = np.tile(accel * cfg.dt, z)
            self.lower[r_acc : r_acc + 3 * z] = -step
            self.upper[r_acc : r_acc + 3 * z] = step
        if nd:
            self.lower[r_slk : r_slk + nd] = 0.0
            self.upper[r_slk : r_slk + nd] = OSQP_INF
        self.lower[r_cane:] = -OSQP_INF
        self.upper[r_cane:] = OSQP_INF
        self.floor_depths = cfg.floor_depths()
        self._climb: List[NDArray[np.float64]] = []
        np.clip(self.lower, -OSQP_INF, OSQP_INF, out=self.lower)
        np.clip(self.upper, -OSQP_INF, OSQP_INF, out=self.upper)
        # per-cycle work buffers (the cycle allocates as little as it can)
        self.x_warm = np.zeros(n)
        self.b_buf = np.empty((z, 5))
        self.b_buf[:, 4] = -cfg.dt
        self.acc_step = None if accel is None else np.minimum(accel * cfg.dt, OSQP_INF)

        # cost: 0.5 z'Pz + q'z with P = 2 W
        qm = np.asarray(cfg.Q)
        qt = np.asarray(cfg.Q_terminal)
        rm = np.asarray(cfg.R)
        sm = np.asarray(cfg.S)
        x_blocks = [qm] * (z - 1) + [qt]
        p_x = sp.block_diag(x_blocks, format="csc")
        tri = sp.diags([np.full(z, 2.0), np.full(z - 1, -1.0), np.full(z - 1, -1.0)], [0, 1, -1])
        tri = sp.lil_matrix(tri)
        tri[z - 1, z - 1] = 1.0  # u_{Z-1} appears in one difference only
        p_u = sp.kron(sp.eye(z), rm) + sp.kron(tri, sm)
        blocks = [p_u, p_x]
        if n_psi:
            blocks.append(sp.csc_matrix((n_psi, n_psi)))  # the headings cost nothing themselves
        if self.elastic:
            # a small quadratic term keeps the slack's cost strictly convex for ADMM; a slack
            # stays zero as long as its rows' multipliers are below the linear price
            blocks.append(sp.diags(np.full(nd, ELASTIC_CURVATURE)))
        elif nd:
            blocks.append(sp.diags(np.repeat(cfg.slack_weights(), z)))
        p_full = 2.0 * sp.block_diag(blocks, format="csc")
        self.p = sp.triu(p_full, format="csc")
        # dense: one small matrix-vector product per pass is cheaper than scipy's sparse one
        self.p_dense = p_full.toarray()
        self.q = np.zeros(n)
        if self.elastic:
            # the starting price: the assembly writes q[:od] only, the restoration raises it
            self.q[od:] = cfg.elastic_weight
        self.rm, self.sm, self.qm, self.qt = rm, sm, qm, qt
        self.mu_pow = cfg.mu ** np.arange(z)

        self.a_pattern = a_pattern
        # A with this cycle's values (written by `assemble`), for the row values of a solution
        self.a_current = a_pattern.copy()
        self._ax = np.zeros(pat.count)
        self.row_shift = self._dual_shift_map()

    def _dual_shift_map(self) -> NDArray[np.int64]:
        """For each constraint row, the row of the same constraint one step later (itself at
        the last step)."""
        z = self.config.horizon
        r = self.rows
        shift = np.arange(r["n"])

        def per_k(start: int, count: int, width: int) -> None:
            idx = start + np.arange(count * width).reshape(count, width)
            shift[idx[:-1].ravel()] = idx[1:].ravel()

        per_k(r["dyn"], z, 3)
        if self.n_psi:
            per_k(r["trl"], z, 1)
            per_k(r["hdg"], z, 1)
        per_k(r["ub"], z, 3)
        if self.accel is not None:
            per_k(r["acc"], z, 3)
        if self.nd:
            for agent in range(self.nd // z):
                per_k(r["slk"] + agent * z, z, 1)
        for side in range(self.n_cane // max(z, 1)):
            per_k(r["cane"] + side * z, z, 1)
        if self.m:
            for block in range(self.config.agents * self.m):
                per_k(r["cbf"] + block * z, z, 1)
        if self.floor:
            for block in range(self.config.agents * self.m):
                per_k(r["flr"] + block * z, z, 1)
        return shift

    def _next_columns(
        self, agent: int, ox: int, op: int, ks: NDArray[np.int64]
    ) -> NDArray[np.int64]:
        """(Z, width) columns of an agent's barrier at x_{k+1}: the robot's on (x, y), the
        user's on (x, y, theta) and psi_{k+1} when the headings are variables."""
        cols = ox + 3 * ks[:, None] + np.arange(2 if agent == 0 else 3)[None, :]
        if agent == 1 and self.n_psi:
            cols = np.concatenate([cols, op + ks[:, None]], axis=1)
        return cols

    def objective(self, z: NDArray[np.float64]) -> float:
        """The QP's objective `0.5 z'Pz + q'z` at z with this cycle's q (constants left out)."""
        return float(z @ (0.5 * (self.p_dense @ z) + self.q))

    def setup_matrix(self) -> sp.csc_matrix:
        """A with its full pattern for OSQP's set-up: structural entries that are zero now get a
        placeholder 1 so that none is dropped (the values are rewritten every cycle)."""
        a_setup = self.a_pattern.copy()
        values = self.a_values[self.a_order]
        a_setup.data = values + (values == 0.0)
        return a_setup

    def assemble(
        self,
        x0: NDArray[np.float64],
        x_bar: NDArray[np.float64],
        u_bar: NDArray[np.float64],
        vt: NDArray[np.float64],
        ref: NDArray[np.float64],
        obs: NDArray[np.float64],
        phi: float,
        headings: NDArray[np.float64],
        up: NDArray[np.float64],
        margins: Optional[NDArray[np.float64]],
        h_bar: Optional[List[NDArray[np.float64]]] = None,
    ) -> NDArray[np.float64]:
        """Write this cycle's numbers into `q`, `lower`, `upper` and the value slots; returns the
        values of A in CSC order (OSQP's `Ax`). `headings` (Z+1,) are the user's headings psi_k
        along x_bar: the nominal of the coupled trailer's rows, or held. `margins` (agents *
        m_max * Z,) backs each CBF row off (ordered agent, obstacle slot, k) on top of the
        configured `cbf_margin`; None for none. `h_bar` holds per agent the exact barrier
        values (m, Z+1) along x_bar at these headings, for the floor's rows (evaluated here when
        not given)."""
        cfg = self.config
        z = cfg.horizon
        dt = cfg.dt
        vals = self.a_values
        lower, upper, q = self.lower, self.upper, self.q
        r = self.rows

        # dynamics
        th = x_bar[:z, 2]
        c = np.cos(th)
        s = np.sin(th)
        ux, uy = u_bar[:, 0], u_bar[:, 1]
        a02 = dt * (-s * ux - c * uy)
        a12 = dt * (c * ux - s * uy)
        bvals = self.b_buf
        bvals[:, 0] = -dt * c
        bvals[:, 1] = dt * s
        bvals[:, 2] = -bvals[:, 1]
        bvals[:, 3] = bvals[:, 0]
        vals[self.sl_b] = bvals.ravel()
        dyn = slice(r["dyn"], r["dyn"] + 3 * z)
        rhs = lower[dyn].reshape(z, 3)
        rhs[0] = x0
        if z > 1:
            xth = vals[self.sl_xth].reshape(z - 1, 2)
            np.negative(a02[1:], out=xth[:, 0])
            np.negative(a12[1:], out=xth[:, 1])
            rhs[1:, 0] = -a02[1:] * th[1:]
            rhs[1:, 1] = -a12[1:] * th[1:]
            rhs[1:, 2] = 0.0
        upper[dyn] = lower[dyn]

        # acceleration: first row is relative to the applied command
        if self.acc_step is not None:
            lower[r["acc"] : r["acc"] + 3] = up - self.acc_step
            upper[r["acc"] : r["acc"] + 3] = up + self.acc_step

        if self.n_psi:
            sl_next, sl_prev = self.sl_trl
            trl = slice(r["trl"], r["trl"] + z)
            trailer_rows(cfg, x_bar, headings, vals[sl_next], vals[sl_prev], lower[trl])
            upper[trl] = lower[trl]
            hdg = slice(r["hdg"], r["hdg"] + z)
            np.subtract(headings[1:], cfg.heading_step_max, out=lower[hdg])
            np.add(headings[1:], cfg.heading_step_max, out=upper[hdg])

        if self.n_cane:
            cane_rows(cfg, x_bar, headings, lower[r["cane"] : r["cbf"]].reshape(2, z))

        # CBF rows
        if self.m:
            for agent, (sl_next, sl_prev) in enumerate(self.sl_cbf):
                rows0 = r["cbf"] + agent * self.m * z
                cbf_rows(
                    x_bar,
                    obs,
                    agent == 1,
                    cfg,
                    phi,
                    headings,
                    self.m,
                    vals[sl_next],
                    vals[sl_prev],
                    lower[rows0 : rows0 + self.m * z],
                )
            if margins is not None:
                lower[r["cbf"] : r["flr"]] += margins
            if self.kinds == 2:
                static = np.zeros((self.m, 1), dtype=bool)
                static[: obs.shape[0], 0] = cfg.static_obstacles(obs)
                for slots in self.cbf_slots:
                    vals[slots["slack"]] = ~static
                    vals[slots["slack_static"]] = static
            if self.floor:
                self._floor_rows(x_bar, obs, phi, headings, h_bar)

        # linear cost (the weights are symmetric)
        qu = q[: 3 * z].reshape(z, 3)
        np.multiply(self.mu_pow[:, None], (-2.0 * vt) @ self.rm, out=qu)
        qu[0] -= 2.0 * self.sm @ up
        xd = ref[1:].copy()
        xd[:, 2] = x_bar[1:, 2] + wrap(xd[:, 2] - x_bar[1:, 2])
        qx = q[3 * z : 6 * z].reshape(z, 3)
        np.matmul(xd, -2.0 * self.qm, out=qx)
        qx[-1] = -2.0 * self.qt @ xd[-1]
        if self.floor:
            self._floor_climb(q)

        self._ax = vals[self.a_order]
        return self._ax

    def _floor_rows(
        self,
        x_bar: NDArray[np.float64],
        obs: NDArray[np.float64],
        phi: float,
        headings: NDArray[np.float64],
        h_bar: Optional[List[NDArray[np.float64]]],
    ) -> None:
        """The floor's rows `G_{k+1} x_{k+1} >= G_{k+1} x_bar_{k+1} - max(h_{k+1} + depth, 0)`
        on the floored obstacles, with the CBF rows' coefficients G just written: the floor
        where x_bar meets it, no deeper than x_bar where it does not."""
        cfg = self.config
        z = cfg.horizon
        m_act = obs.shape[0]
        lower = self.lower
        vals = self.a_values
        floored = cfg.floor_obstacles(obs, x_bar[0, :2])
        self._climb.clear()
        for agent, (sl_next, _) in enumerate(self.sl_cbf):
            start = self.rows["flr"] + agent * self.m * z
            bound = lower[start : start + self.m * z].reshape(self.m, z)
            bound[:] = -OSQP_INF
            coefficients = vals[sl_next]
            vals[self.sl_floor[agent]] = coefficients
            if not floored.any():
                continue
            if h_bar is None:
                h = barrier(cfg, x_bar, obs, agent == 1, phi, headings)[0]
            else:
                h = h_bar[agent]
            width = self.floor_slots[agent].shape[2]
            nominal = x_bar[1:, :width] if width < 4 else np.column_stack([x_bar, headings])[1:]
            g = coefficients.reshape(self.m, z, width)[:m_act]
            linear = np.einsum("mkw,kw->mk", g, nominal)
            above = h[:, 1:] + self.floor_depths[agent]
            rows = linear - np.maximum(above, 0.0)
            bound[:m_act][floored] = rows[floored]
            below = floored[:, None] & (above < 0.0)
            if below.any():
                # the gradient of an l1 price on the steps below the floor
                climb = -CLIMB_WEIGHT * (g * below[..., None]).sum(axis=0)  # (z, width)
                self._climb.append(climb)

    def _floor_climb(self, q: NDArray[np.float64]) -> None:
        """Where the plan is below the floor, its rows only hold it there; the QP's cost gets the
        gradient of an l1 price (`CLIMB_WEIGHT`) on those steps' states, so the step climbs
        back."""
        z = self.config.horizon
        if self.n_psi:
            q[self.op : self.od] = 0.0  # the headings' cost is this term's alone
        qx = q[3 * z : 6 * z].reshape(z, 3)
        for climb in self._climb:
            qx[:, : min(climb.shape[1], 3)] += climb[:, :3]
            if climb.shape[1] == 4:
                q[self.op : self.od] += climb[:, 3]

    def cbf_row_values(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """`A z` of the CBF rows at a QP point z, with the last assembly's coefficients."""
        self.a_current.data[:] = self._ax
        return (self.a_current @ z)[self.rows["cbf"] : self.rows["flr"]]
