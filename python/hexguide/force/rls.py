"""The RLS estimator of the generalised external force (paper eqs. 5-9).

`RlsEstimator` estimates Lambda from samples tau_obs = J^T Lambda + e; its first six entries are
the user's wrench on the base. The filter itself runs in C++ (`_core.RlsEstimator`).
"""

from __future__ import annotations

from typing import Any, Optional

from .. import _core
from .._validation import in_interval, integer_at_least

__all__ = ["MAX_DIM", "RlsEstimator"]

#: The most unknowns (and measurements per sample) the filter takes: it keeps several
#: dim x dim matrices and each update costs O(dim^3), so beyond this an estimator would take
#: hundreds of megabytes and seconds per sample; the hexapod needs 24.
MAX_DIM: int = _core.RlsEstimator.max_dim


class RlsEstimator(_core.RlsEstimator):
    """Recursive least squares with exponential forgetting ``alpha`` and weight ``D``.

    After samples (H_n, y_n) the estimate minimises
    ``sum_n alpha^(N-n) ||y_n - H_n x||^2_D + alpha^N ||x - x_0||^2_(P_0^-1)``
    (eqs. 5-8 as mended in docs/force.md). See ``docs/force.md``.

    Parameters
    ----------
    dim : int
        Number of unknowns n.
    forgetting : float
        alpha in (0, 1].
    weight : (m, m) array, optional
        D, symmetric positive definite; None means the identity for samples of any size.
    initial : (n,) array, optional
        Lambda_0 (default zeros).
    initial_covariance : (n, n) array, optional
        P_0, symmetric positive definite (default the identity).

    `dim` and the measurement size are at most `MAX_DIM`. One estimator may be shared between
    threads: it serialises its own calls, and large updates run without the GIL.
    """

    def __init__(
        self,
        dim: int,
        forgetting: float,
        weight: Optional[Any] = None,
        initial: Optional[Any] = None,
        initial_covariance: Optional[Any] = None,
    ) -> None:
        dim = integer_at_least(dim, "dim", 1)
        if dim > MAX_DIM:
            raise ValueError(
                f"dim must be <= {MAX_DIM}, got {dim}: the filter keeps dim x dim matrices "
                f"(8 dim^2 bytes each) and costs O(dim^3) per update"
            )
        forgetting = in_interval(forgetting, "forgetting", 0.0, 1.0, True, False)
        super().__init__(dim, forgetting, weight, initial, initial_covariance)
