"""OSQP for the FC-MPC: set up once per configuration, then updated in place and warm-started
every cycle (osqp-python 1.x)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, Optional, Tuple

import numpy as np
import osqp
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .config import MPCConfig
    from .layout import QPLayout

__all__ = ["INEXACT", "OSQP_INF", "SOLVED", "OSQPCycle"]

# OSQP's infinity: bounds are stored clamped to it so that each cycle's update skips the clamp
OSQP_INF = float(osqp.constant("OSQP_INFTY"))
SOLVED = osqp.SolverStatus.OSQP_SOLVED
INEXACT = (
    osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
    osqp.SolverStatus.OSQP_MAX_ITER_REACHED,
    osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED,
)


def settings(cfg: MPCConfig) -> Dict[str, Any]:
    """The OSQP settings of a configuration (see docs/mpc.md for the choices)."""
    return dict(
        verbose=False,
        eps_abs=cfg.osqp_eps_abs,
        eps_rel=cfg.osqp_eps_rel,
        max_iter=cfg.osqp_max_iter,
        polishing=cfg.osqp_polish,
        warm_starting=True,
        rho=cfg.osqp_rho,
        alpha=cfg.osqp_alpha,
        adaptive_rho=True,
        # a fixed interval: OSQP's automatic one (0) is a fraction of the set-up time, so it
        # would change with the machine's load, and with it every iterate
        adaptive_rho_interval=50,
        check_termination=5,
        scaling=cfg.osqp_scaling,
        time_limit=cfg.osqp_time_limit if cfg.osqp_time_limit > 0 else 1e10,
    )


class OSQPCycle:
    """One OSQP instance for one QP layout: `update` writes a cycle's data, `solve` runs it."""

    def __init__(self, cfg: MPCConfig, layout: QPLayout) -> None:
        self.settings = settings(cfg)
        self.osqp = osqp.OSQP()
        self.osqp.setup(
            layout.p, layout.q, layout.setup_matrix(), layout.lower, layout.upper, **self.settings
        )
        # the compiled solver behind osqp.OSQP: calling it directly skips the wrapper's per-call
        # copies, clamps and result namespaces; the wrapper is the fallback
        ext = getattr(self.osqp, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "warm_start", "solve", "info", "solution")
        needed += ("update_settings", "get_settings")
        self._ext = ext if ext is not None and all(hasattr(ext, a) for a in needed) else None
        self._max_iter = int(self.settings["max_iter"])

    def set_max_iter(self, count: int) -> None:
        """The iteration cap of the next solves (the cycle's remaining budget)."""
        count = max(int(count), 1)
        if count == self._max_iter:
            return
        self._max_iter = count
        if self._ext is not None:
            current = self._ext.get_settings()
            current.max_iter = count
            self._ext.update_settings(current)
        else:
            self.osqp.update_settings(max_iter=count)

    def update(
        self,
        q: NDArray[np.float64],
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
        ax: NDArray[np.float64],
    ) -> None:
        """New linear cost, bounds (already within +-OSQP_INF) and A values in CSC order."""
        if self._ext is not None:
            self._ext.update_data_vec(q=q, l=lower, u=upper)
            self._ext.update_data_mat(P_x=None, P_i=None, A_x=ax, A_i=None)
        else:
            self.osqp.update(q=q, l=lower, u=upper, Ax=ax)

    def solve(
        self, x_warm: NDArray[np.float64], y_warm: NDArray[np.float64]
    ) -> Tuple[Any, Optional[NDArray[np.float64]], Optional[NDArray[np.float64]]]:
        """Warm-start and solve; (info, x, y) with x, y copies owned by the caller. Both starts
        are always given: a missing dual start would leave the previous solve's `y` in place,
        and the result would depend on the planner's history."""
        if self._ext is not None:
            self._ext.warm_start(x_warm, y_warm)
            self._ext.solve()
            solution = self._ext.solution
            return self._ext.info, solution.x, solution.y
        self.osqp.warm_start(x=x_warm, y=y_warm)
        res = self.osqp.solve(raise_error=False)
        return res.info, res.x, res.y
