import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import hexguide
from hexguide import RlsEstimator


def well_conditioned(rng, rows, cols):
    q, _ = np.linalg.qr(rng.normal(size=(rows, cols)))
    v, _ = np.linalg.qr(rng.normal(size=(cols, cols)))
    return q @ np.diag(rng.uniform(0.5, 2.0, size=cols)) @ v.T


def random_spd(rng, n, lo, hi):
    u, _ = np.linalg.qr(rng.normal(size=(n, n)))
    m = u @ np.diag(rng.uniform(lo, hi, size=n)) @ u.T
    return 0.5 * (m + m.T)


def batch(alpha, d, p0, x0, samples):
    """The weighted, exponentially-forgetting least-squares problem solved directly."""
    n_samples = len(samples)
    a = alpha**n_samples * np.linalg.inv(p0)
    b = a @ x0
    for k, (h, y) in enumerate(samples):
        w = alpha ** (n_samples - 1 - k)
        a += w * h.T @ d @ h
        b += w * h.T @ d @ y
    return np.linalg.solve(a, b), np.linalg.inv(a)


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    alpha=st.floats(0.8, 1.0),
    steps=st.integers(1, 40),
)
def test_estimate_equals_batch_weighted_least_squares(seed, alpha, steps):
    rng = np.random.default_rng(seed)
    n = 24
    d = random_spd(rng, n, 0.2, 5.0)
    p0 = random_spd(rng, n, 0.5, 50.0)
    x0 = rng.normal(size=n)
    truth = rng.normal(size=n) * 10.0
    rls = RlsEstimator(n, alpha, weight=d, initial=x0, initial_covariance=p0)
    samples = []
    for _ in range(steps):
        h = well_conditioned(rng, n, n)
        y = h @ truth + rng.normal(size=n)
        samples.append((h, y))
        out = rls.update(h, y)
    ref, p_ref = batch(alpha, d, p0, x0, samples)
    assert np.linalg.norm(out - ref) <= 1e-8 * np.linalg.norm(ref)
    np.testing.assert_array_equal(out, rls.estimate)
    p = rls.covariance
    assert np.linalg.norm(p - p_ref) <= 1e-8 * np.linalg.norm(p_ref)
    np.testing.assert_array_equal(p, p.T)
    # Positive semi-definite to rounding, repaired or not (a sample of size 1e41 pins a
    # direction down to a variance of 1e-53, which reads as 0 or -1e-22 beside 0.6).
    eig = np.linalg.eigvalsh(p)
    assert eig.min() >= -1e-12 * eig.max()


def test_rectangular_samples_without_weight_match_batch():
    rng = np.random.default_rng(1)
    n = 6
    rls = RlsEstimator(n, 0.97)
    samples = []
    for k in range(50):
        m = 1 + k % 4
        h = rng.normal(size=(m, n))
        y = rng.normal(size=m)
        samples.append((h, y))
        rls.update(h, y)
    # D = I of each sample's size, P_0 = I, x_0 = 0.
    a = 0.97**50 * np.eye(n)
    b = np.zeros(n)
    for k, (h, y) in enumerate(samples):
        a += 0.97 ** (49 - k) * h.T @ h
        b += 0.97 ** (49 - k) * h.T @ y
    np.testing.assert_allclose(rls.estimate, np.linalg.solve(a, b), rtol=1e-9, atol=1e-12)


def test_recovers_base_wrench_from_noisy_hexapod_like_samples():
    rng = np.random.default_rng(5)
    n = 24
    wrench = np.array([20.0, -3.0, 5.0, 0.4, -0.2, 2.0])
    truth = np.concatenate([wrench, rng.normal(size=18) * 30.0])
    rls = RlsEstimator(n, 0.95)
    for _ in range(300):
        h = well_conditioned(rng, n, n)
        rls.update(h, h @ truth + 0.01 * rng.normal(size=n))
    np.testing.assert_allclose(rls.estimate[:6], wrench, atol=0.02)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", ["H", "y"])
def test_nonfinite_samples_are_rejected_and_counted(bad, where):
    rng = np.random.default_rng(2)
    rls = RlsEstimator(4, 0.9)
    h = rng.normal(size=(4, 4))
    rls.update(h, rng.normal(size=4))
    before, p_before = rls.estimate, rls.covariance
    hb, yb = h.copy(), rng.normal(size=4)
    if where == "H":
        hb[1, 2] = bad
    else:
        yb[3] = bad
    out = rls.update(hb, yb)
    np.testing.assert_array_equal(out, before)
    np.testing.assert_array_equal(rls.covariance, p_before)
    assert rls.rejected_nonfinite == 1 and rls.rejected == 1 and rls.accepted == 1
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("alpha", [0.0, -0.1, 1.0000001, 2.0, math.nan, math.inf])
def test_forgetting_outside_unit_interval_is_rejected(alpha):
    with pytest.raises(ValueError, match="forgetting"):
        RlsEstimator(3, alpha)


def test_forgetting_of_one_is_allowed():
    assert RlsEstimator(3, 1.0).forgetting == 1.0


@pytest.mark.parametrize(
    "weight, fragment",
    [
        (np.diag([1.0, -1.0, 1.0]), "weight must be symmetric positive definite"),
        (np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "symmetric positive definite"),
        (np.zeros((3, 3)), "symmetric positive definite"),
        (np.full((3, 3), np.nan), "symmetric positive definite"),
        (np.eye(3)[:2], "weight must be square"),
        (np.ones(3), "weight must have shape"),
    ],
)
def test_bad_weight_is_rejected(weight, fragment):
    with pytest.raises(ValueError, match=fragment):
        RlsEstimator(3, 0.9, weight=weight)


def test_bad_arguments_name_themselves():
    with pytest.raises(ValueError, match="dim"):
        RlsEstimator(0, 0.9)
    with pytest.raises(TypeError, match="dim"):
        RlsEstimator(2.5, 0.9)
    with pytest.raises(TypeError, match="forgetting"):
        RlsEstimator(3, "0.9")
    with pytest.raises(ValueError, match="initial must have shape"):
        RlsEstimator(3, 0.9, initial=np.zeros(4))
    with pytest.raises(ValueError, match="initial must be finite"):
        RlsEstimator(3, 0.9, initial=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="initial_covariance must have shape"):
        RlsEstimator(3, 0.9, initial_covariance=np.eye(2))
    with pytest.raises(ValueError, match="initial_covariance must be symmetric positive"):
        RlsEstimator(3, 0.9, initial_covariance=-np.eye(3))
    with pytest.raises(TypeError, match="weight"):
        RlsEstimator(3, 0.9, weight="eye")
    # An empty array is not the default (None): it is refused, naming the argument.
    for name, empty in (
        ("weight", np.zeros((0, 0))),
        ("initial", np.zeros(0)),
        ("initial_covariance", np.zeros((0, 0))),
    ):
        with pytest.raises(ValueError, match=f"{name} must not be empty"):
            RlsEstimator(3, 0.9, **{name: empty})


def test_update_shape_errors_name_the_argument():
    rls = RlsEstimator(3, 0.9, weight=np.eye(2))
    with pytest.raises(ValueError, match=r"H must have shape \(2,3\), got \(3,3\)"):
        rls.update(np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"y must have shape \(2,\), got \(3,\)"):
        rls.update(np.zeros((2, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="H must have shape"):
        rls.update(np.zeros(3), np.zeros(3))
    with pytest.raises(TypeError, match="H"):
        rls.update(np.array([["a"] * 3] * 2), np.zeros(2))
    assert rls.accepted == 0 and rls.rejected == 0


def test_reset_returns_to_prior():
    rls = RlsEstimator(2, 0.9, initial=[1.0, 2.0], initial_covariance=np.eye(2) * 3)
    rls.update(np.eye(2), [5.0, 5.0])
    rls.reset()
    np.testing.assert_array_equal(rls.estimate, [1.0, 2.0])
    np.testing.assert_array_equal(rls.covariance, np.eye(2) * 3)
    assert rls.accepted == 0


def test_exported_from_package():
    assert hexguide.RlsEstimator is RlsEstimator


@settings(max_examples=60, deadline=None)
@given(
    h=st.lists(st.floats(-1e200, 1e200, allow_nan=False), min_size=9, max_size=9),
    y=st.lists(st.floats(-1e200, 1e200, allow_nan=False), min_size=3, max_size=3),
)
def test_estimate_and_covariance_stay_finite_for_any_finite_sample(h, y):
    rls = RlsEstimator(3, 0.9)
    rls.update(np.eye(3), [1.0, 2.0, 3.0])
    good = rls.estimate
    out = rls.update(np.array(h).reshape(3, 3), np.array(y))
    assert np.all(np.isfinite(out)) and np.all(np.isfinite(rls.covariance))
    p = rls.covariance
    np.testing.assert_array_equal(p, p.T)
    # Positive semi-definite to rounding, repaired or not (a sample of size 1e41 pins a
    # direction down to a variance of 1e-53, which reads as 0 or -1e-22 beside 0.6).
    eig = np.linalg.eigvalsh(p)
    assert eig.min() >= -1e-12 * eig.max()
    if rls.rejected:
        np.testing.assert_array_equal(out, good)
    # The estimator keeps working afterwards.
    after = rls.update(np.eye(3), [1.0, 2.0, 3.0])
    assert np.all(np.isfinite(after))
