# Type stubs of the private C++ extension; the public API is the hexguide package.
import numpy as np
from numpy.typing import NDArray

with_pcl: bool
