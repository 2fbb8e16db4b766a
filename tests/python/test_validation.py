import math

import numpy as np
import pytest

from hexguide import _validation as v


def test_real_array_accepts_and_converts():
    out = v.real_array([[1, 2, 3]], "cloud", shape=(None, 3))
    assert out.dtype == np.float64 and out.flags.c_contiguous and out.shape == (1, 3)


@pytest.mark.parametrize(
    "value, error, fragment",
    [
        ("abc", TypeError, "cloud must be an array"),
        (np.array([["a", "b", "c"]]), TypeError, "real numbers"),
        (np.zeros((4, 2)), ValueError, r"shape \(n, 3\), got \(4, 2\)"),
        (np.zeros(3), ValueError, r"shape \(n, 3\), got \(3,\)"),
    ],
)
def test_real_array_rejects(value, error, fragment):
    with pytest.raises(error, match=fragment):
        v.real_array(value, "cloud", shape=(None, 3))


def test_real_array_nonfinite_flag():
    with pytest.raises(ValueError, match="finite"):
        v.real_array([np.nan], "state", allow_nonfinite=False)
    assert np.isnan(v.real_array([np.nan], "state")[0])


def test_scalars():
    assert v.positive(0.1, "resolution") == 0.1
    with pytest.raises(ValueError, match="resolution must be > 0"):
        v.positive(0.0, "resolution")
    with pytest.raises(TypeError, match="k must be an integer"):
        v.integer_at_least(1.5, "k", 1)
    with pytest.raises(ValueError, match="k must be >= 1"):
        v.integer_at_least(0, "k", 1)
    with pytest.raises(TypeError):
        v.finite(True, "x")
    with pytest.raises(ValueError, match=r"alpha must be in \(0.0, 1.0\]"):
        v.in_interval(0.0, "alpha", 0.0, 1.0, low_open=True, high_open=False)
    assert v.in_interval(1.0, "alpha", 0.0, 1.0, low_open=True, high_open=False) == 1.0


def test_real_allows_infinity_but_not_nan():
    assert v.real(-math.inf, "z_min") == -math.inf
    assert v.real(np.float32(2.5), "z_min") == 2.5
    with pytest.raises(ValueError, match="z_min must not be NaN"):
        v.real(math.nan, "z_min")
    with pytest.raises(TypeError, match="z_min must be a real number"):
        v.real("1", "z_min")


def test_finite_tuple_names_the_entry():
    assert v.finite_tuple(np.array([1, 2, 3]), "pose", ("x", "y", "theta")) == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match=r"pose must have 3 entries \(x, y, theta\), got 2"):
        v.finite_tuple((0.0, 0.0), "pose", ("x", "y", "theta"))
    with pytest.raises(ValueError, match=r"pose\[1\] must be finite"):
        v.finite_tuple((0.0, math.inf, 0.0), "pose", ("x", "y", "theta"))
    for bad in (5.0, "xy", None):
        with pytest.raises(TypeError, match=r"center must be a sequence \(x, y\)"):
            v.finite_tuple(bad, "center", ("x", "y"))


def test_grid_shape():
    assert v.grid_shape((3, np.int64(4))) == (3, 4)
    for bad in ((3,), (1, 2, 3), 5, "ab"):
        with pytest.raises(ValueError, match=r"shape must be \(ny, nx\)"):
            v.grid_shape(bad)
    with pytest.raises(ValueError, match=r"shape\[1\] must be >= 1"):
        v.grid_shape((3, 0))
    with pytest.raises(TypeError, match=r"shape\[0\] must be an integer"):
        v.grid_shape((2.5, 3))


def test_real_array_names_a_one_axis_shape_as_a_tuple():
    with pytest.raises(ValueError, match=r"motor_torque must have shape \(18,\), got \(17,\)"):
        v.real_array(np.zeros(17), "motor_torque", shape=(18,))
