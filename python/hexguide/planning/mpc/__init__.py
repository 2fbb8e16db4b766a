"""Force-compliance MPC with robot-user control barrier functions on OSQP (paper eqs. 12-23).

One QP per SQP pass over `z = (u_0..u_{Z-1}, x_1..x_Z, delta)`: the kinematics of eq. 12 and the
CBF rows of eq. 20 are linearised about the shifted previous solution (rolled out exactly from the
current state), the cost of eq. 22 is quadratic and constant. OSQP is set up once per
configuration with the sparsity pattern sized for `m_max` obstacles; each cycle writes new values
into `Ax`, `q`, `l`, `u` through index maps built at set-up, and warm-starts from the shifted
previous primal and dual solution. A cycle runs a bounded number of such passes, each step
checked on the exact nonlinear problem. See docs/mpc.md for the formulation as implemented.

Modules: `config` (MPCConfig), `solution` (MPCSolution), `kinematics` (eq. 12, limits, planning
frame), `barrier` (the CBF values and linearised rows), `exact` (a plan on the exact problem),
`layout` (the QP's fixed pattern and the per-cycle assembly), `solver` (OSQP set up once, updated
in place), `sqp` (the passes of a cycle), `fallback` (shifted plan or smooth stop), `planner`
(FCMPC, the cycle).
"""

from __future__ import annotations

from .config import MPCConfig
from .kinematics import rollout
from .planner import FCMPC
from .solution import MPCSolution

__all__ = ["FCMPC", "MPCConfig", "MPCSolution", "rollout"]
