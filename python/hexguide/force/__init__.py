"""User-force interaction (paper Sec. III.A(1)): joint torques -> wrench -> compliance velocity.

Modules in data-flow order: `robot_model` (the hexapod's description), `estimation` (tau_obs and
J^T from the robot's measurements, fed to the RLS), `rls` (the estimator of eqs. 5-9),
`compliance` (impulse and v_tgt, eqs. 10-11).
"""

from __future__ import annotations

from .compliance import ForceCompliance, ForceConfig
from .estimation import EstimatorConfig, ForceEstimator, Measurement
from .rls import RlsEstimator

__all__ = [
    "EstimatorConfig",
    "ForceCompliance",
    "ForceConfig",
    "ForceEstimator",
    "Measurement",
    "RlsEstimator",
]
