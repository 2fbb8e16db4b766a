import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexguide import ForceCompliance, ForceConfig


def cfg(**kw):
    base = dict(
        dt=0.01,
        window=10,
        gamma=1.0,
        mass=10.0,
        yaw_inertia=0.5,
        force_deadband=1.0,
        moment_deadband=0.2,
        max_velocity=(100.0, 100.0, 100.0),
        max_acceleration=None,
        initial_velocity="history",
    )
    base.update(kw)
    return ForceConfig(**base)


def test_history_mode_with_gamma_one_is_newton_for_a_free_body():
    # v_N = v_{N-Nr} + W^-1 * integral of the wrench: a body of inertia W pushed from rest.
    fc = ForceCompliance(cfg())
    wrench = np.array([20.0, -15.0, 0.0, 0.0, 0.0, 5.0])
    for n in range(1, 101):
        v = fc.update(wrench)
        expected = np.array([20.0 / 10.0, -15.0 / 10.0, 5.0 / 0.5]) * n * 0.01
        np.testing.assert_allclose(v, expected, rtol=1e-12)


@settings(max_examples=20, deadline=None)
@given(
    gamma=st.floats(0.5, 0.999),
    window=st.integers(1, 30),
    force=st.floats(2.0, 50.0),
    periods=st.integers(1, 5),
)
def test_history_mode_adds_one_discounted_impulse_per_window(gamma, window, force, periods):
    fc = ForceCompliance(cfg(gamma=gamma, window=window))
    for _ in range(periods * window):
        v = fc.update([force, 0.0, 0.0])
    per_window = force * 0.01 * (1.0 - gamma**window) / (1.0 - gamma) / 10.0
    assert v[0] == pytest.approx(periods * per_window, rel=1e-9)
    assert v[1] == 0.0 and v[2] == 0.0


@settings(max_examples=20, deadline=None)
@given(gamma=st.floats(0.5, 0.999), window=st.integers(1, 30), moment=st.floats(0.3, 10.0))
def test_zero_mode_settles_at_the_geometric_impulse(gamma, window, moment):
    fc = ForceCompliance(cfg(gamma=gamma, window=window, initial_velocity="zero"))
    for k in range(1, 2 * window + 1):
        v = fc.update([0.0, 0.0, moment])
        n = min(k, window)
        expected = moment * 0.01 * (1.0 - gamma**n) / (1.0 - gamma) / 0.5
        assert v[2] == pytest.approx(expected, rel=1e-9)


def test_deadband_zeroes_each_component_and_release_stops_the_robot():
    fc = ForceCompliance(cfg())
    for _ in range(20):
        v = fc.update([5.0, 0.5, 0.1])  # only Fx is outside its dead-band
    assert v[0] > 0 and v[1] == 0.0 and v[2] == 0.0
    v = fc.update([0.9, 0.0, 0.0])
    np.testing.assert_array_equal(v, 0.0)
    # After release the window still holds the push, but the dead-band keeps v_tgt at zero.
    for _ in range(5):
        np.testing.assert_array_equal(fc.update(np.zeros(6)), 0.0)


def test_velocity_and_acceleration_limits():
    fc = ForceCompliance(cfg(max_velocity=(0.5, 0.3, 0.7), max_acceleration=(1.0, 1.0, 2.0)))
    prev = np.zeros(3)
    for _ in range(200):
        v = fc.update([200.0, -200.0, 50.0])
        assert np.all(np.abs(v - prev) <= np.array([1.0, 1.0, 2.0]) * 0.01 + 1e-12)
        prev = v
    np.testing.assert_allclose(v, [0.5, -0.3, 0.7])
    # Release: rate-limited decay to zero, never overshooting.
    vs = [fc.update(np.zeros(3)) for _ in range(100)]
    assert np.all(np.diff([x[0] for x in vs]) <= 0)
    np.testing.assert_array_equal(vs[-1], 0.0)


def test_measured_velocity_is_used_as_v_tgt0():
    fc = ForceCompliance(cfg(window=1))
    # With N_r = 1, v_tgt0 is the measured velocity of the previous step.
    fc.update([10.0, 0.0, 0.0], velocity=[0.3, 0.0, 0.0])
    v = fc.update([10.0, 0.0, 0.0], velocity=[0.0, 0.0, 0.0])
    assert v[0] == pytest.approx(0.3 + 10.0 * 0.01 / 10.0)


def test_reset():
    fc = ForceCompliance(cfg())
    fc.update([30.0, 0, 0])
    fc.reset()
    np.testing.assert_array_equal(fc.velocity, 0.0)
    np.testing.assert_array_equal(fc.impulse, 0.0)


@pytest.mark.parametrize(
    "field, value, error",
    [
        ("dt", 0.0, ValueError),
        ("window", 0, ValueError),
        ("window", 2.5, TypeError),
        ("gamma", 0.0, ValueError),
        ("gamma", 1.2, ValueError),
        ("mass", -1.0, ValueError),
        ("yaw_inertia", 0.0, ValueError),
        ("force_deadband", -1.0, ValueError),
        ("moment_deadband", float("nan"), ValueError),
        ("max_velocity", (1.0, 0.0, 1.0), ValueError),
        ("max_velocity", (1.0, 1.0), ValueError),
        ("max_acceleration", (1.0, float("inf"), 1.0), ValueError),
        ("initial_velocity", "last", ValueError),
    ],
)
def test_config_validation_names_the_field(field, value, error):
    with pytest.raises(error, match=field):
        cfg(**{field: value})


def test_config_is_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ForceConfig().mass = 3.0


def test_bad_wrench_input():
    fc = ForceCompliance()
    with pytest.raises(ValueError, match="wrench must have shape"):
        fc.update(np.zeros(4))
    with pytest.raises(ValueError, match="wrench must be finite"):
        fc.update([np.nan, 0, 0])
    with pytest.raises(ValueError, match="velocity must have shape"):
        fc.update(np.zeros(3), velocity=np.zeros(2))
    with pytest.raises(TypeError, match="config"):
        ForceCompliance(config={"mass": 3})
    np.testing.assert_array_equal(fc.velocity, 0.0)
