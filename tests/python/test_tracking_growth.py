"""Moving obstacles' predicted ellipses grow by the position uncertainty the prediction adds over
the horizon; static ones and every step-0 ellipse stay the fitted ones. Checked against a direct
numpy mixture computation from the filter's own model states and covariances."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexguide import _core
from hexguide.tracking import ObstacleTracker, TrackerConfig


def _mixture_growth(f, steps: int, dt: float, growth_sigmas: float) -> np.ndarray:
    """The growth per step written out from the models: the mixture's position covariance at T
    (spread between the models included), the square root of the increase of its largest
    eigenvalue since T = 0, scaled by the moving weight clip((0.5 - p_static) / 0.4, 0, 1)."""
    c = _core.ObstacleFilterConfig()
    mu = np.array(f.probabilities)
    weight = float(np.clip((0.5 - mu[0]) / 0.4, 0.0, 1.0))
    sigmas2 = []
    for k in range(steps + 1):
        T = k * dt
        A = _core.obstacle_transition(T)
        means, covs = [], []
        for j in range(3):
            m = _core.MotionModel(j)
            means.append((A @ f.model_state(m))[:2])
            covs.append(
                (A @ f.model_covariance(m) @ A.T + _core.obstacle_process_noise(m, T, c))[:2, :2]
            )
        mean = sum(w * x for w, x in zip(mu, means))
        cov = sum(w * (P + np.outer(x - mean, x - mean)) for w, x, P in zip(mu, means, covs))
        sigmas2.append(np.linalg.eigvalsh(cov)[-1])
    sigmas2 = np.array(sigmas2)
    return growth_sigmas * weight * np.sqrt(np.maximum(sigmas2 - sigmas2[0], 0.0))


def _track(speed: float, frames: int, seed: int) -> _core.ObstacleFilter:
    rng = np.random.default_rng(seed)
    f = _core.ObstacleFilter(TrackerConfig().filter_config(), [0.0, 0.0, 0.3, 0.2, 0.0])
    for k in range(1, frames):
        f.predict(0.1)
        f.update([speed * 0.1 * k + rng.normal(0, 0.03), rng.normal(0, 0.03), 0.3, 0.2, 0.0])
    return f


@pytest.mark.parametrize("speed, frames", [(0.0, 40), (1.2, 30), (0.4, 8), (0.0, 3)])
def test_growth_matches_a_direct_mixture_computation(speed, frames):
    f = _track(speed, frames, seed=int(10 * speed) + frames)
    plain = f.predict_horizon(20, 0.1, 0.0, 0.0)
    grown = f.predict_horizon(20, 0.1, 0.0, 1.5)
    expected = _mixture_growth(f, 20, 0.1, 1.5)
    np.testing.assert_allclose(grown[:, 2] - plain[:, 2], expected, atol=1e-12)
    np.testing.assert_allclose(grown[:, 3] - plain[:, 3], expected, atol=1e-12)
    np.testing.assert_allclose(grown[:, [0, 1, 4]], plain[:, [0, 1, 4]], atol=0.0)


def test_a_walker_grows_with_the_horizon_and_a_box_does_not():
    walker = ObstacleTracker()
    box = ObstacleTracker()
    rng = np.random.default_rng(1)
    for k in range(30):
        noise = rng.normal(0, 0.03, 2)
        walker.update(0.1 * k, [[1.2 * 0.1 * k + noise[0], noise[1], 0.3, 0.2, 0.0]])
        box.update(0.1 * k, [[2.0 + noise[0], 1.0 + noise[1], 0.3, 0.2, 0.0]])
    w = walker.predict(20, 0.1, growth_sigmas=1.0).ellipses[0]
    w0 = walker.predict(20, 0.1, growth_sigmas=0.0).ellipses[0]
    growth = w[:, 2] - w0[:, 2]
    assert growth[0] == 0.0
    assert np.all(np.diff(growth) > 0.0)
    # the constant-velocity model's velocity and process noise alone give ~0.45 m at 2 s
    assert 0.3 < growth[-1] < 1.0
    # the default is half of it
    half = walker.predict(20, 0.1).ellipses[0, :, 2] - w0[:, 2]
    np.testing.assert_allclose(half, 0.5 * growth, atol=1e-12)
    b = box.predict(20, 0.1, growth_sigmas=1.0).ellipses[0]
    b0 = box.predict(20, 0.1, growth_sigmas=0.0).ellipses[0]
    np.testing.assert_array_equal(b, b0)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 3.0), st.integers(2, 30), st.floats(0.0, 4.0), st.integers(0, 1000))
def test_growth_is_non_negative_and_monotone_in_the_horizon(speed, frames, sigmas, seed):
    f = _track(speed, frames, seed)
    plain = f.predict_horizon(25, 0.1, 0.0, 0.0)
    grown = f.predict_horizon(25, 0.1, 0.0, sigmas)
    growth = grown[:, 2] - plain[:, 2]
    assert growth[0] == 0.0
    assert np.all(growth >= 0.0) and np.all(np.diff(growth) >= -1e-12)
    np.testing.assert_allclose(grown[:, 3] - plain[:, 3], growth, atol=1e-12)


def test_bad_growth_is_refused():
    with pytest.raises(ValueError, match="growth_sigmas"):
        TrackerConfig(growth_sigmas=-1.0)
    tracker = ObstacleTracker()
    tracker.update(0.0, [[0.0, 0.0, 0.3, 0.2, 0.0]])
    with pytest.raises(ValueError, match="growth_sigmas"):
        tracker.predict(5, 0.1, growth_sigmas=float("nan"))
