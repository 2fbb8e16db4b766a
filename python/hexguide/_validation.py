"""Argument checks shared by the public entry points.

Every public function validates its input here so that errors name the argument and say what
was expected, and so that the C++ kernels only ever see contiguous arrays of the right dtype.
"""

from __future__ import annotations

import math
from typing import Any, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

#: The physical ranges every entry point holds positions and ellipses to. A map coordinate
#: beyond 1e9 m loses more than a metre in float32 (at 1e39 it overflows) and no map of the
#: Earth needs it; an ellipse semi-axis outside [1e-6, 1e6] m squares to 0 or to inf in the
#: barrier and the filters, and no obstacle is that small or that large.
MAX_COORDINATE = 1e9
AXIS_RANGE = (1e-6, 1e6)


def real_array(
    value: Any,
    name: str,
    shape: Optional[Sequence[Optional[int]]] = None,
    dtype: Any = np.float64,
    allow_nonfinite: bool = True,
) -> NDArray[Any]:
    """Return `value` as a C-contiguous array of `dtype`, checking its shape.

    `shape` entries of None accept any size along that axis. Raises TypeError for non-numeric
    input and ValueError for a wrong shape or, unless `allow_nonfinite`, NaN/inf entries.
    """
    array = as_numeric_array(value, name)
    if array.dtype == object or array.dtype.kind not in "fiub":
        raise TypeError(f"{name} must hold real numbers, got dtype {array.dtype}")
    if shape is not None:
        expected = str(tuple("n" if s is None else s for s in shape)).replace("'", "")
        if array.ndim != len(shape) or any(
            s is not None and s != got for s, got in zip(shape, array.shape)
        ):
            raise ValueError(f"{name} must have shape {expected}, got {array.shape}")
    array = np.ascontiguousarray(array, dtype=dtype)
    if not allow_nonfinite and not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return array


def as_numeric_array(value: Any, name: str) -> NDArray[Any]:
    """`np.asarray(value)` with errors that name the argument: TypeError for strings, None and
    objects numpy cannot take, ValueError for ragged nested sequences."""
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}")
    try:
        return np.asarray(value)
    except ValueError as error:
        # numpy >= 1.24 refuses ragged nesting ("inhomogeneous shape ...")
        raise ValueError(
            f"{name} must be a rectangular array of real numbers (rows of equal length): {error}"
        ) from None
    except (TypeError, OverflowError) as error:
        raise TypeError(f"{name} must be an array of real numbers: {error}") from None


def positive(value: Any, name: str) -> float:
    """A finite float > 0."""
    number = finite(value, name)
    if number <= 0.0:
        raise ValueError(f"{name} must be > 0, got {number}")
    return number


def non_negative(value: Any, name: str) -> float:
    """A finite float >= 0."""
    number = finite(value, name)
    if number < 0.0:
        raise ValueError(f"{name} must be >= 0, got {number}")
    return number


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    return float(value)


def real(value: Any, name: str) -> float:
    """A real number as float; +-inf is accepted (it reads as "no limit"), NaN is not."""
    number = _number(value, name)
    if math.isnan(number):
        raise ValueError(f"{name} must not be NaN")
    return number


def finite(value: Any, name: str) -> float:
    """A finite real number as float."""
    number = _number(value, name)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number}")
    return number


def finite_tuple(value: Any, name: str, fields: Sequence[str]) -> Tuple[float, ...]:
    """A sequence of finite reals, one per entry of `fields` (e.g. a pose ("x", "y", "theta"));
    a bad entry is named `name[i]` in the error."""
    spec = "(" + ", ".join(fields) + ")"
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be a sequence {spec}")
    try:
        items = tuple(value)
    except TypeError:
        raise TypeError(f"{name} must be a sequence {spec}") from None
    if len(items) != len(fields):
        raise ValueError(f"{name} must have {len(fields)} entries {spec}, got {len(items)}")
    return tuple(finite(item, f"{name}[{i}]") for i, item in enumerate(items))


def integer_at_least(value: Any, name: str, minimum: int) -> int:
    """An int >= minimum (bools are rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}")
    number = int(value)
    if number < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {number}")
    return number


def in_interval(
    value: Any, name: str, low: float, high: float, low_open: bool, high_open: bool
) -> float:
    """A finite float in the interval with the given open/closed ends."""
    number = finite(value, name)
    below = number <= low if low_open else number < low
    above = number >= high if high_open else number > high
    if below or above:
        interval = f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
        raise ValueError(f"{name} must be in {interval}, got {number}")
    return number


def grid_shape(value: Any, name: str = "shape") -> Tuple[int, int]:
    """A grid shape (ny, nx) of two ints >= 1."""
    dims = () if isinstance(value, (str, bytes, int)) else tuple(value)
    if len(dims) != 2:
        raise ValueError(f"{name} must be (ny, nx), got {value!r}")
    return integer_at_least(dims[0], f"{name}[0]", 1), integer_at_least(dims[1], f"{name}[1]", 1)
