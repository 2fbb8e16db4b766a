# Type stubs of the private C++ extension; the public API is the hexguide package.
import numpy as np
from numpy.typing import NDArray

with_pcl: bool

def mpc_cbf(
    states: NDArray[np.float64],
    ellipses: NDArray[np.float64],
    d_safe: float,
    user: bool,
    s: float,
    cane_angle: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
