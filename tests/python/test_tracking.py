"""Obstacle filter against independent references, the tracker's contracts and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from hexguide import ObstacleTracker, TrackerConfig, TrackStatus, _core

HALF_PI = np.pi / 2
MEASURED = [0, 1, 6, 7, 8]
PINNED = {0: [2, 3, 4, 5], 1: [4, 5], 2: []}


# --- model matrices -------------------------------------------------------------------------


def test_transition_is_eq_32_with_identity_shape_block():
    T = 0.13
    A = np.eye(9)
    A[0, 2] = A[1, 3] = A[2, 4] = A[3, 5] = T
    A[0, 4] = A[1, 5] = T * T / 2
    np.testing.assert_allclose(_core.obstacle_transition(T), A, atol=1e-15)


@pytest.mark.parametrize("model", [0, 1, 2])
def test_process_noise_matches_van_loan(model):
    """Discrete Q of each continuous white-noise model by Van Loan's matrix exponential."""
    c = _core.ObstacleFilterConfig()
    T = 0.17
    F = np.zeros((9, 9))
    G = np.zeros((9, 9))
    if model >= 1:
        F[0, 2] = F[1, 3] = 1.0
    if model == 2:
        F[2, 4] = F[3, 5] = 1.0
        G[4, 4] = G[5, 5] = c.q_jerk
    elif model == 1:
        G[2, 2] = G[3, 3] = c.q_velocity
    else:
        G[0, 0] = G[1, 1] = c.q_static
    G[6, 6] = G[7, 7] = c.q_axis
    G[8, 8] = c.q_theta
    M = np.block([[-F, G], [np.zeros((9, 9)), F.T]]) * T
    E = scipy.linalg.expm(M)
    Phi = E[9:, 9:].T
    Q = Phi @ E[:9, 9:]
    got = _core.obstacle_process_noise(_core.MotionModel(model), T, c)
    np.testing.assert_allclose(got, Q, atol=1e-12)
    if model == 2:  # the model's own transition is eq. 32
        np.testing.assert_allclose(Phi, _core.obstacle_transition(T), atol=1e-12)


# --- textbook Kalman and IMM reference ------------------------------------------------------


def theta_var(c, a, b):
    s2 = c.sigma_axis**2
    cap = HALF_PI**2
    return c.sigma_theta**2 + s2 * cap / ((a - b) ** 2 * cap + s2)


def initial_track(c, z0):
    """A new track's state and covariance at its first measured ellipse, and the measurement
    matrix."""
    H = np.zeros((5, 9))
    H[range(5), MEASURED] = 1.0
    x = np.zeros(9)
    x[[0, 1, 6, 7, 8]] = z0
    P = np.diag(
        [c.sigma_position**2] * 2
        + [c.sigma_velocity0**2] * 2
        + [c.sigma_acceleration0**2] * 2
        + [c.sigma_axis**2] * 2
        + [theta_var(c, z0[2], z0[3])]
    )
    return x, P, H


def reference_imm(c, measurements, dt):
    """A direct numpy IMM (Blom and Bar-Shalom) over the same three models."""
    x, P0, H = initial_track(c, measurements[0])
    xs, Ps = [], []
    for j in range(3):
        xj, Pj = x.copy(), P0.copy()
        xj[PINNED[j]] = 0
        Pj[PINNED[j], :] = 0
        Pj[:, PINNED[j]] = 0
        xs.append(xj)
        Ps.append(Pj)
    mu = np.array(c.initial_probability)
    rates = np.array(c.leave_rate)
    for z in measurements[1:]:
        leave = 1 - np.exp(-rates * dt)
        Pi = np.tile(leave[:, None] / 2, (1, 3))
        np.fill_diagonal(Pi, 1 - leave)
        cbar = Pi.T @ mu
        A = _core.obstacle_transition(dt)
        new_x, new_P = [], []
        for j in range(3):
            w = Pi[:, j] * mu / cbar[j]
            x0 = sum(w[i] * xs[i] for i in range(3))
            P0 = sum(w[i] * (Ps[i] + np.outer(xs[i] - x0, xs[i] - x0)) for i in range(3))
            x0[PINNED[j]] = 0
            P0[PINNED[j], :] = 0
            P0[:, PINNED[j]] = 0
            Q = _core.obstacle_process_noise(_core.MotionModel(j), dt, c)
            new_x.append(A @ x0)
            new_P.append(A @ P0 @ A.T + Q)
        xs, Ps, mu = new_x, new_P, cbar
        xc = sum(m * xx for m, xx in zip(mu, xs))
        R = np.diag(
            [c.sigma_position**2] * 2 + [c.sigma_axis**2] * 2 + [theta_var(c, xc[6], xc[7])]
        )
        loglik = np.zeros(3)
        for j in range(3):
            y = z - H @ xs[j]
            S = H @ Ps[j] @ H.T + R
            K = Ps[j] @ H.T @ np.linalg.inv(S)
            xs[j] = xs[j] + K @ y
            Ps[j] = (np.eye(9) - K @ H) @ Ps[j]  # textbook form
            S2, y2 = S[:2, :2], y[:2]
            loglik[j] = -0.5 * (y2 @ np.linalg.solve(S2, y2) + np.log(np.linalg.det(S2)))
        w = np.log(mu) + loglik
        mu = np.exp(w - w.max())
        mu = np.maximum(mu / mu.sum(), 1e-9)  # the documented floor on model probabilities
        mu /= mu.sum()
    xc = sum(m * xx for m, xx in zip(mu, xs))
    Pc = sum(m * (Pj + np.outer(xj - xc, xj - xc)) for m, xj, Pj in zip(mu, xs, Ps))
    return xc, Pc, mu


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_filter_matches_reference_imm(seed):
    rng = np.random.default_rng(seed)
    c = _core.ObstacleFilterConfig()
    # Elongated, unambiguous shape so both sides use the same labelling.
    zs = [
        np.array([0.1 * k * (seed + 1), 0.05 * k, 0.5, 0.2, 0.3]) + rng.normal(0, 0.02, 5)
        for k in range(25)
    ]
    f = _core.ObstacleFilter(c, zs[0])
    for z in zs[1:]:
        f.predict(0.1)
        f.update(z)
    x, P, mu = reference_imm(c, zs, 0.1)
    np.testing.assert_allclose(f.state, x, atol=1e-9)
    np.testing.assert_allclose(f.covariance, P, atol=1e-9)
    np.testing.assert_allclose(f.probabilities, mu, atol=1e-9)


def reference_kalman(c, measurements, dt, model):
    """A textbook numpy Kalman filter of one motion model over the 9-state."""
    x, P, H = initial_track(c, measurements[0])
    x[PINNED[model]] = 0
    P[PINNED[model], :] = 0
    P[:, PINNED[model]] = 0
    A = _core.obstacle_transition(dt)
    Q = _core.obstacle_process_noise(_core.MotionModel(model), dt, c)
    for z in measurements[1:]:
        x, P = A @ x, A @ P @ A.T + Q
        R = np.diag([c.sigma_position**2] * 2 + [c.sigma_axis**2] * 2 + [theta_var(c, x[6], x[7])])
        K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
        x, P = x + K @ (z - H @ x), (np.eye(9) - K @ H) @ P
    return x, P


@pytest.mark.parametrize(
    "name, model", [("static", 0), ("constant-velocity", 1), ("constant-acceleration", 2)]
)
def test_one_motion_model_alone_is_a_textbook_kalman_filter(name, model):
    """`motion_model` other than "imm" (the paper's single filter of eq. 32 for the ablation)."""
    c = TrackerConfig(motion_model=name).filter_config()
    assert c.single_model == model
    rng = np.random.default_rng(model)
    zs = [
        np.array([0.12 * k, -0.04 * k + 0.002 * k * k, 0.5, 0.2, 0.3]) + rng.normal(0, 0.02, 5)
        for k in range(30)
    ]
    f = _core.ObstacleFilter(c, zs[0])
    for z in zs[1:]:
        f.predict(0.1)
        f.update(z)
    x, P = reference_kalman(c, zs, 0.1, model)
    np.testing.assert_allclose(f.state, x, atol=1e-9)
    np.testing.assert_allclose(f.covariance, P, atol=1e-9)
    np.testing.assert_array_equal(f.probabilities, np.eye(3)[model])


def test_single_model_update_is_the_textbook_step():
    c = _core.ObstacleFilterConfig()
    f = _core.ObstacleFilter(c, [1.0, 2.0, 0.6, 0.3, 0.2])
    f.predict(0.1)
    f.update([1.1, 2.05, 0.61, 0.29, 0.21])
    f.predict(0.1)
    model = _core.MotionModel.CONSTANT_ACCELERATION
    x, P = f.model_state(model), f.model_covariance(model)
    xc = f.state
    z = np.array([1.25, 2.1, 0.62, 0.3, 0.19])
    H = np.zeros((5, 9))
    H[range(5), MEASURED] = 1.0
    R = np.diag([c.sigma_position**2] * 2 + [c.sigma_axis**2] * 2 + [theta_var(c, xc[6], xc[7])])
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    f.update(z)
    np.testing.assert_allclose(f.model_state(model), x + K @ (z - H @ x), atol=1e-12)
    P_new = f.model_covariance(model)
    np.testing.assert_allclose(P_new, (np.eye(9) - K @ H) @ P, atol=1e-12)
    np.testing.assert_allclose(P_new, P_new.T, atol=0)
    assert np.linalg.eigvalsh(P_new).min() > -1e-15


def test_static_model_keeps_velocity_and_acceleration_at_zero():
    c = _core.ObstacleFilterConfig()
    f = _core.ObstacleFilter(c, [0.0, 0.0, 0.5, 0.3, 0.0])
    for k in range(1, 10):
        f.predict(0.1)
        f.update([0.2 * k, 0.0, 0.5, 0.3, 0.0])
    x = f.model_state(_core.MotionModel.STATIC)
    np.testing.assert_array_equal(x[2:6], 0.0)
    np.testing.assert_array_equal(f.model_covariance(_core.MotionModel.STATIC)[2:6], 0.0)
    assert f.probabilities[0] < 1e-3  # a steady walk rules the static hypothesis out


# --- ellipse symmetry -----------------------------------------------------------------------


def quadric(e):
    """The matrix of (p - c)^T M (p - c) = 1: equal for every labelling of one ellipse."""
    _, _, a, b, th = e
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    return R @ np.diag([1 / a**2, 1 / b**2]) @ R.T


ellipses = st.tuples(
    st.floats(-10, 10),
    st.floats(-10, 10),
    st.floats(0.05, 2.0),
    st.floats(0.05, 2.0),
    st.floats(-20, 20),
).map(np.array)


@settings(max_examples=200, deadline=None)
@given(ellipses)
def test_normalize_ellipse_contract_and_idempotence(e):
    n = np.asarray(_core.normalize_ellipse(e))
    assert n[2] >= n[3] > 0 and -HALF_PI < n[4] <= HALF_PI
    np.testing.assert_allclose(quadric(n), quadric(e), rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(_core.normalize_ellipse(n), n)


@settings(max_examples=200, deadline=None)
@given(ellipses, st.floats(0.05, 2.0), st.floats(0.05, 2.0), st.floats(-20, 20))
def test_align_ellipse_is_the_same_ellipse_near_the_reference(e, a_ref, b_ref, th_ref):
    c = _core.ObstacleFilterConfig()
    out = np.asarray(_core.align_ellipse(e, a_ref, b_ref, th_ref, c))
    np.testing.assert_allclose(quadric(out), quadric(e), rtol=1e-9, atol=1e-9)
    assert abs(out[4] - th_ref) <= HALF_PI + 1e-9
    # Idempotent: aligning again changes nothing (up to the tie theta_ref +- pi/2).
    again = np.asarray(_core.align_ellipse(out, a_ref, b_ref, th_ref, c))
    np.testing.assert_allclose(again[:4], out[:4], atol=1e-12)
    assert abs(again[4] - th_ref) == pytest.approx(abs(out[4] - th_ref), abs=1e-9)


def test_swapped_labelling_does_not_disturb_the_track():
    tracker = ObstacleTracker()
    for k in range(20):
        e = [0.0, 0.0, 0.5, 0.3, 0.4] if k % 2 else [0.0, 0.0, 0.3, 0.5, 0.4 - HALF_PI]
        tracker.update(0.1 * k, [e])
    ids, pred = tracker.predict(5, 0.1)
    assert ids.size == 1
    np.testing.assert_allclose(pred[0, :, 2:], np.tile([0.5, 0.3, 0.4], (6, 1)), atol=1e-3)


def test_orientation_crossing_the_wrap_stays_continuous():
    tracker = ObstacleTracker()
    for k in range(30):  # theta turns slowly through +pi/2 == -pi/2
        th = HALF_PI - 0.3 + 0.02 * k
        th = th - np.pi if th > HALF_PI else th
        tracker.update(0.1 * k, [[0.0, 0.0, 0.6, 0.2, th]])
    state = tracker.tracks().states[0]
    theta = float(_core.normalize_ellipse([0, 0, state[6], state[7], state[8]])[4])
    expected = HALF_PI - 0.3 + 0.02 * 29 - np.pi
    assert abs(theta - expected) < 0.1


# --- tracker lifecycle ----------------------------------------------------------------------


def test_lifecycle_confirm_coast_delete_and_stable_ids():
    tracker = ObstacleTracker(TrackerConfig(confirm_hits=3, coast_timeout=0.5))
    box = [[1.0, 1.0, 0.4, 0.3, 0.0]]
    statuses = []
    for k in range(4):
        tracker.update(0.1 * k, box)
        statuses.append(int(tracker.tracks().status[0]))
    assert statuses == [
        TrackStatus.TENTATIVE,
        TrackStatus.TENTATIVE,
        TrackStatus.CONFIRMED,
        TrackStatus.CONFIRMED,
    ]
    assert tracker.predict(3, 0.1, include_tentative=False).ids.tolist() == [0]
    tracker.update(0.4, np.zeros((0, 5)))
    assert tracker.tracks().status.tolist() == [TrackStatus.COASTING]
    tracker.update(0.5, box)
    assert tracker.tracks().status.tolist() == [TrackStatus.CONFIRMED]
    tracker.update(0.9, [])
    assert len(tracker) == 1  # 0.4 s without a hit: still coasting
    tracker.update(1.05, [])
    assert len(tracker) == 0
    tracker.update(1.1, box)
    assert tracker.tracks().ids.tolist() == [1]  # ids are never reused
    status = tracker.status
    assert status.tracks_born == 2 and status.tracks_deleted == 1


def test_a_missed_track_inside_settled_structure_is_retired_and_an_updated_one_is_not():
    # A box tracked for 0.5 s, then given as structure; a walker passing beside it still
    # has its own detection, and one a metre off the wall line keeps coasting.
    tracker = ObstacleTracker()
    box = [2.0, 1.0, 0.4, 0.3, 0.3]
    for k in range(6):
        walker = [0.0, -1.0 + 0.1 * k, 0.25, 0.2, 0.0]
        far = [5.0, 3.0 + 0.12 * k, 0.25, 0.2, 0.0]
        tracker.update(0.1 * k, [box, walker, far])
    assert len(tracker) == 3 and tracker.status.tracks_confirmed == 3
    ids_before = tracker.tracks().ids.tolist()
    # the box's cells are structure now: its detection is gone from the frame
    wall = [2.0, 0.0, 3.0, 0.12, np.pi / 2]  # along x = 2, reaching the box's centre
    status = tracker.update(0.6, [[0.0, -0.4, 0.25, 0.2, 0.0]], settled=[box, wall])
    left = tracker.tracks()
    assert status.tracks_settled == 1
    assert left.ids.tolist() == [ids_before[1], ids_before[2]]
    assert left.status.tolist() == [TrackStatus.CONFIRMED, TrackStatus.COASTING]
    # the walker's track is inside the wall's grown ellipse but was updated: kept. Missed, it
    # would go too.
    tracker.update(0.7, [], settled=[[0.0, -0.3, 0.5, 0.5, 0.0]])
    assert tracker.tracks().ids.tolist() == [ids_before[2]]
    assert tracker.status.tracks_settled == 2
    # settled rows with NaN are ignored; a bad one is refused
    tracker.update(0.8, [], settled=[[np.nan, 0.0, 1.0, 1.0, 0.0]])
    assert len(tracker) == 1
    with pytest.raises(ValueError, match="settled"):
        tracker.update(0.9, [], settled=[[5.0, 3.0, 0.0, 1.0, 0.0]])
    with pytest.raises(ValueError, match="shape"):
        tracker.update(0.9, [], settled=[[5.0, 3.0, 1.0]])
    tracker.reset()
    assert tracker.status.tracks_settled == 0


def test_track_set_erase_keeps_the_order_of_the_others():
    tracks = _core.ObstacleTrackSet(_core.ObstacleFilterConfig(), _core.TrackLifecycleConfig())
    det = np.array([[float(i), 0.0, 0.3, 0.2, 0.0] for i in range(5)])
    tracks.advance(0.0)
    tracks.apply(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), det)
    tracks.erase(np.array([3, 1, 3]))
    ids, *_ = tracks.tracks()
    assert ids.tolist() == [0, 2, 4]
    tracks.erase(np.zeros(0, dtype=np.int64))
    assert tracks.size == 3
    with pytest.raises(ValueError, match="out of range"):
        tracks.erase(np.array([3]))
    assert tracks.size == 3


def test_tentative_tracks_are_hidden_unless_asked():
    tracker = ObstacleTracker()
    tracker.update(0.0, [[0.0, 0.0, 0.3, 0.2, 0.0]])
    assert tracker.predict(4, 0.1).ids.size == 0
    ids, pred = tracker.predict(4, 0.1, include_tentative=True)
    assert ids.tolist() == [0] and pred.shape == (1, 5, 5)
    tracker.update(0.3, [])  # tentative timeout 0.25 s
    assert len(tracker) == 0


def test_gate_rejects_far_detections():
    tracker = ObstacleTracker(TrackerConfig(d_max=0.5, confirm_hits=1))
    tracker.update(0.0, [[0.0, 0.0, 0.3, 0.2, 0.0]])
    tracker.update(0.1, [[0.9, 0.0, 0.3, 0.2, 0.0]])
    assert sorted(tracker.tracks().ids.tolist()) == [0, 1]


def test_inflation_grows_with_uncertainty_and_horizon():
    tracker = ObstacleTracker()
    for k in range(10):
        tracker.update(0.1 * k, [[0.15 * k, 0.0, 0.3, 0.2, 0.0]])
    _, plain = tracker.predict(20, 0.1, growth_sigmas=0.0)
    pred = tracker.predict(20, 0.1, inflate_sigmas=2.0, growth_sigmas=0.0)
    grow = pred.ellipses[0, :, 2] - plain[0, :, 2]
    assert np.all(grow > 0) and np.all(np.diff(grow) > 0)
    np.testing.assert_allclose(pred.ellipses[0, :, 2] - pred.ellipses[0, :, 3], 0.1, atol=0.02)
    np.testing.assert_allclose(pred.ellipses[..., :2], plain[..., :2])
    assert pred.velocities[0] == pytest.approx([1.5, 0.0], abs=0.1)
    # The track set predicts each track as its filter alone would (the filter's horizon is
    # checked against a direct mixture computation below).
    f = _core.ObstacleFilter(tracker.config.filter_config(), [0.0, 0.0, 0.3, 0.2, 0.0])
    for k in range(1, 10):
        f.predict(0.1)
        f.update([0.15 * k, 0.0, 0.3, 0.2, 0.0])
    np.testing.assert_allclose(pred.ellipses[0], f.predict_horizon(20, 0.1, 2.0), atol=1e-12)


def test_horizon_matches_a_direct_mixture_computation():
    c = _core.ObstacleFilterConfig()
    f = _core.ObstacleFilter(c, [0.0, 0.0, 0.5, 0.3, 0.1])
    rng = np.random.default_rng(4)
    for k in range(1, 8):  # few frames: the three models still disagree
        f.predict(0.1)
        f.update([0.12 * k + rng.normal(0, 0.02), 0.03 * k, 0.5, 0.3, 0.1])
    steps, dt, k_sigma = 15, 0.2, 2.5
    got = f.predict_horizon(steps, dt, k_sigma)
    mu = np.array(f.probabilities)
    for k in range(steps + 1):
        T = k * dt
        A = _core.obstacle_transition(T)
        means, covs = [], []
        for j in range(3):
            m = _core.MotionModel(j)
            means.append((A @ f.model_state(m))[:2])
            Q = _core.obstacle_process_noise(m, T, c)
            covs.append((A @ f.model_covariance(m) @ A.T + Q)[:2, :2])
        mean = sum(w * x for w, x in zip(mu, means))
        cov = sum(w * (P + np.outer(x - mean, x - mean)) for w, x, P in zip(mu, means, covs))
        grow = k_sigma * np.sqrt(np.linalg.eigvalsh(cov)[-1])
        shape = _core.normalize_ellipse([0, 0, *f.state[6:9]])
        np.testing.assert_allclose(got[k, :2], mean, atol=1e-12)
        np.testing.assert_allclose(got[k, 2:4], shape[2:4] + grow, atol=1e-12)
        assert got[k, 4] == pytest.approx(shape[4])


# --- prediction contract under arbitrary input ----------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.lists(ellipses, min_size=0, max_size=6),
        min_size=1,
        max_size=12,
    ),
    st.lists(st.floats(1e-6, 50.0), min_size=12, max_size=12),
    st.integers(0, 25),
    st.floats(0.0, 3.0),
)
def test_prediction_contract(frames, gaps, steps, inflate):
    tracker = ObstacleTracker(TrackerConfig(confirm_hits=1))
    t = 0.0
    for rows, gap in zip(frames, gaps):
        t += gap
        tracker.update(t, np.array(rows).reshape(-1, 5))
    ids, pred = tracker.predict(steps, 0.1, inflate_sigmas=inflate, include_tentative=True)
    assert pred.shape == (ids.size, steps + 1, 5)
    assert len(set(ids.tolist())) == ids.size
    assert np.all(np.isfinite(pred))
    a, b, th = pred[..., 2], pred[..., 3], pred[..., 4]
    assert np.all(a >= b) and np.all(b > 0)
    assert np.all(th > -HALF_PI) and np.all(th <= HALF_PI)


# --- bad input ------------------------------------------------------------------------------


def test_nonfinite_rows_are_dropped_and_counted():
    tracker = ObstacleTracker()
    rows = np.array(
        [[0.0, 0.0, 0.3, 0.2, 0.0], [np.nan, 1.0, 0.3, 0.2, 0.0], [1.0, np.inf, 0.3, 0.2, 0.0]]
    )
    status = tracker.update(0.0, rows)
    assert status.rows_dropped_nonfinite == 2 and status.tracks_alive == 1
    status = tracker.update(0.1, [[0.0, 0.0, np.nan, 0.2, 0.0]])
    assert status.rows_dropped_nonfinite == 3
    pred = tracker.predict(10, 0.1, inflate_sigmas=1.0, include_tentative=True)
    assert np.all(np.isfinite(pred.ellipses)) and np.all(np.isfinite(pred.velocities))


def test_stale_frames_are_dropped_and_counted():
    tracker = ObstacleTracker()
    tracker.update(1.0, [[0.0, 0.0, 0.3, 0.2, 0.0]])
    before = tracker.tracks()
    for t in (1.0, 0.5):
        status = tracker.update(t, [[5.0, 5.0, 0.3, 0.2, 0.0]])
    assert status.frames_dropped_stale == 2 and status.frames == 1
    assert tracker.tracks().ids.tolist() == before.ids.tolist()
    assert status.last_time == 1.0


@pytest.mark.parametrize(
    "value, error, fragment",
    [
        (np.zeros((2, 4)), ValueError, r"ellipses must have shape \(m, 5\)"),
        (np.zeros(5) + 1, ValueError, r"ellipses must have shape \(m, 5\)"),
        (np.ones((1, 1, 5)), ValueError, "ellipses must have shape"),
        ([[0.0, 0.0, -0.3, 0.2, 0.0]], ValueError, "semi-axes"),
        ([[0.0, 0.0, 0.3, 0.0, 0.0]], ValueError, "semi-axes"),
        ("abc", TypeError, "ellipses"),
        (np.array([["a"] * 5]), TypeError, "ellipses"),
    ],
)
def test_bad_ellipses_raise(value, error, fragment):
    tracker = ObstacleTracker()
    with pytest.raises(error, match=fragment):
        tracker.update(0.0, value)
    assert len(tracker) == 0 and tracker.status.frames == 0
    # a bad row next to a NaN row: the frame raises before any counter changes
    with pytest.raises(ValueError, match="semi-axes"):
        tracker.update(0.0, [[np.nan] * 5, [0.0, 0.0, -1.0, 0.5, 0.0]])
    assert tracker.status == ObstacleTracker().status


def test_bad_time_and_predict_arguments_raise():
    tracker = ObstacleTracker()
    with pytest.raises(ValueError, match="t must be finite"):
        tracker.update(float("nan"), [])
    with pytest.raises(TypeError, match="t must be a real number"):
        tracker.update("now", [])
    with pytest.raises(ValueError, match="steps"):
        tracker.predict(-1, 0.1)
    with pytest.raises(TypeError, match="steps"):
        tracker.predict(True, 0.1)
    with pytest.raises(ValueError, match="dt"):
        tracker.predict(5, 0.0)
    with pytest.raises(ValueError, match="inflate_sigmas"):
        tracker.predict(5, 0.1, inflate_sigmas=-1.0)
    ids, pred = tracker.predict(5, 0.1)
    assert ids.shape == (0,) and pred.shape == (0, 6, 5)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"d_max": 0.0}, "d_max"),
        ({"gate_sigmas": -1.0}, "gate_sigmas"),
        ({"confirm_hits": 0}, "confirm_hits"),
        ({"coast_timeout": -1.0}, "coast_timeout"),
        ({"sigma_position": 0.0}, "sigma_position"),
        ({"q_jerk": -1.0}, "q_jerk"),
        ({"initial_probability": (0.5, 0.5, 0.5)}, "initial_probability"),
        ({"leave_rate": (0.1, -0.1, 0.1)}, "leave_rate"),
        ({"leave_rate": (0.1, 0.1)}, "leave_rate"),
        ({"motion_model": "kalman"}, "motion_model must be one of imm, static"),
    ],
)
def test_config_validation(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        TrackerConfig(**kwargs)


def test_config_type_errors():
    with pytest.raises(TypeError, match="config"):
        ObstacleTracker(config={"d_max": 1.0})
    with pytest.raises(TypeError, match="confirm_hits"):
        TrackerConfig(confirm_hits=2.5)
    with pytest.raises(TypeError, match="motion_model must be a str"):
        TrackerConfig(motion_model=2)
    with pytest.raises(ValueError, match="sigma_axis"):
        bad = _core.ObstacleFilterConfig()
        bad.sigma_axis = -1.0
        _core.ObstacleFilter(bad, [0, 0, 1, 1, 0])


def test_track_set_refuses_rows_that_are_not_integers_in_range():
    tracks = _core.ObstacleTrackSet(_core.ObstacleFilterConfig(), _core.TrackLifecycleConfig())
    det = np.array([[0.0, 0.0, 0.3, 0.2, 0.0]])
    tracks.advance(0.0)
    tracks.apply(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), det)
    tracks.advance(0.1)
    with pytest.raises(TypeError, match="track_rows must be an array of integers"):
        tracks.apply(np.array([0.5]), np.array([0]), det)
    for row in (-1, 1, 2**40):
        with pytest.raises(ValueError, match="track row out of range"):
            tracks.apply(np.array([row]), np.array([0]), det)
    assert tracks.size == 1


def test_config_reaches_every_field_of_the_cpp_filter_and_lifecycle():
    cpp_fields = [
        name
        for name in dir(_core.ObstacleFilterConfig())
        if not name.startswith("_") and name != "validate"
    ]
    # Values unlike any default, so a field left at its C++ default shows.
    changed = {name: 0.5 + 0.01 * i for i, name in enumerate(cpp_fields)}
    changed["initial_probability"] = (0.2, 0.3, 0.5)
    changed["leave_rate"] = (0.7, 0.8, 0.9)
    # the C++ single_model is TrackerConfig's motion_model, by name
    del changed["single_model"]
    config = TrackerConfig(
        **changed,
        motion_model="constant-velocity",
        confirm_hits=7,
        tentative_timeout=0.3,
        coast_timeout=2.5,
    )
    filt = config.filter_config()
    for name, value in changed.items():
        assert getattr(filt, name) == pytest.approx(value), name
    assert filt.single_model == 1
    life = config.lifecycle_config()
    assert (life.confirm_hits, life.tentative_timeout, life.coast_timeout) == (7, 0.3, 2.5)
