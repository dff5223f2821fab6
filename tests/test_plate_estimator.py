"""The plate estimator on known signals (issue 13): exactness on a pure sine, convergence
from a 20 % period error within 3 periods, bias and jitter under 1 cm noise, and tracking
of a drifting period and amplitude."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from orbitland_viz import plate_motion
from orbitland_viz.plate_estimator import EstimatorParams, PlateEstimator, filter_series
from orbitland_viz.scenario import Platform

H = 1.0 / 50.0           # the default measurement rate, 50 Hz


def _errors(plat: Platform, *, period_error=0.0, amplitude_error=0.0, phase_error=0.0,
            sigma=0.01, seed=0, duration=60.0):
    t = np.arange(0.0, duration, H)
    y = plate_motion.position(plat, t)[0]
    y = y + sigma * np.random.default_rng(seed).standard_normal(t.size)
    t0 = plat.period * (1 + period_error)
    est = filter_series(y, H, plat.amplitude * (1 + amplitude_error), t0,
                        plat.phase + phase_error, EstimatorParams.from_noise(sigma, t0))
    tr = plate_motion.truth(plat, t)
    err = est - tr
    err[:, 2] = (err[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return t, err


def _settle(t, ok):
    bad = np.flatnonzero(~ok)
    return 0.0 if bad.size == 0 else float(t[min(bad[-1] + 1, t.size - 1)])


def test_a_pure_sine_from_the_exact_guess_stays_exact():
    _, err = _errors(Platform(), sigma=0.0)
    assert np.max(np.abs(err)) < 1e-9


@pytest.mark.parametrize("period_error", [0.2, -0.2, 0.15, -0.15])
def test_converges_from_a_20_percent_period_error_within_three_periods(period_error):
    plat = Platform()
    t, err = _errors(plat, period_error=period_error, amplitude_error=0.2, phase_error=0.5)
    # within 1 % of T, 2 cm of A (4σ of its jitter) and 0.05 rad, and staying there
    ok = ((np.abs(err[:, 1]) < 0.01 * plat.period) & (np.abs(err[:, 0]) < 0.02)
          & (np.abs(err[:, 2]) < 0.05))
    settle = _settle(t, ok)
    assert settle < 3 * plat.period, settle
    assert settle < 1.5 * plat.period        # measured ≈ 3.3 s: the margin is wide


def test_the_error_decays_to_round_off_without_noise():
    """The convergence rate: from 20 % off the first period brings T̂ within 0.2 %, then
    the error shrinks geometrically, by about 3x per period (measured 6e-3, 1.7e-3,
    5.7e-4, ... 9e-8 s over 12 periods)."""
    plat = Platform()
    t, err = _errors(plat, period_error=0.2, sigma=0.0)
    per = [np.max(np.abs(err[(t >= k * 5.0) & (t < (k + 1) * 5.0), 1])) for k in range(12)]
    assert per[0] > 0.5                       # the first guess is 1 s off
    assert per[1] < 0.01
    assert all(b < 0.5 * a for a, b in itertools.pairwise(per[1:]))
    assert per[11] < 1e-6


def test_bias_and_jitter_under_one_centimetre_noise():
    plat = Platform()
    means, stds = [], []
    for seed in range(12):
        t, err = _errors(plat, period_error=0.15, sigma=0.01, seed=seed)
        late = err[t > 20.0]
        means.append(late.mean(axis=0))
        stds.append(late.std(axis=0))
    bias, jitter = np.mean(means, axis=0), np.mean(stds, axis=0)
    # measured: bias (0.6 mm, 0.4 ms, 1 mrad), jitter (2.4 mm, 6 ms, 6 mrad)
    assert abs(bias[0]) < 2e-3 and abs(bias[1]) < 3e-3 and abs(bias[2]) < 3e-3
    assert jitter[0] < 5e-3 and jitter[1] < 0.015 and jitter[2] < 0.012
    # the noise is averaged: the jitter is well below σ = 1 cm in position terms
    assert jitter[0] < 0.01 / 2


@pytest.mark.parametrize("rate", [0.01, -0.01])
def test_tracks_a_drifting_period_and_amplitude(rate):
    plat = Platform(period_rate=rate, amplitude_rate=0.004)
    t, err = _errors(plat, period_error=0.15, sigma=0.01)
    late = t > 20.0
    # the period estimate lags the drift by ~3.6 s' worth (0.036 s at |Ṫ| = 0.01 s/s),
    # the phase, which the landing needs, stays within 0.05 rad
    assert np.max(np.abs(err[late, 1])) < 0.08
    assert 0.02 < abs(np.mean(err[late, 1])) < 0.05
    assert np.sign(np.mean(err[late, 1])) == -np.sign(rate)      # a lag, not noise
    assert np.max(np.abs(err[late, 2])) < 0.05
    assert np.max(np.abs(err[late, 0])) < 0.02
    # the same filter without drift in its truth would be off by the drift itself
    assert abs(plate_motion.period_at(plat, 60.0) - plat.period) > 0.5


def test_the_python_wrapper_runs_the_same_steps():
    plat = Platform()
    t = np.arange(0.0, 10.0, H)
    y = plate_motion.position(plat, t)[0] + 0.01 * np.random.default_rng(3).standard_normal(
        t.size)
    prm = EstimatorParams.from_noise(0.01, 6.0)
    series = filter_series(y, H, 0.5, 6.0, plat.phase, prm)
    est = PlateEstimator(0.5, 6.0, plat.phase, prm)
    for k, v in enumerate(y):
        est.update(float(v), H if k else 0.0)
    a, period, ph = est.estimate
    assert (a, period) == (series[-1, 0], series[-1, 1])
    assert math.isclose(ph, (series[-1, 2] + math.pi) % (2 * math.pi) - math.pi,
                        abs_tol=1e-12)


# --- the filter's step against an independent EKF (issue 33) ------------------------------

def _transition(x: np.ndarray, h: float) -> np.ndarray:
    """The oscillator's exact map over h: (a, b) turned by ωh, ω kept."""
    a, b, w = x
    c, s = math.cos(w * h), math.sin(w * h)
    return np.array([a * c + b * s, -a * s + b * c, w])


def _numerical_jacobian(x: np.ndarray, h: float, d: float = 1e-6) -> np.ndarray:
    cols = [(_transition(x + d * e, h) - _transition(x - d * e, h)) / (2 * d)
            for e in np.eye(3)]
    return np.array(cols).T


_X = np.array([0.31, -0.42, 1.7])
_P = np.array([[0.04, 0.01, -0.003], [0.01, 0.05, 0.002], [-0.003, 0.002, 0.09]])


def _one_step(y: float, h: float, r: float, q_ab: float, q_w: float):
    est = PlateEstimator(1.0, 5.0, 0.0, EstimatorParams(r, q_ab, q_w))
    est.state[:3] = _X
    est.state[3:] = _P.ravel()
    est.update(y, h)
    return est.state[:3].copy(), est.state[3:].reshape(3, 3).copy()


@pytest.mark.parametrize("h", [0.02, 0.3])
def test_the_covariance_is_predicted_with_the_linearization_of_finite_differences(h):
    """With a sample of no weight (r huge) the step is the prediction alone: x⁻ = f(x),
    P⁻ = F P Fᵀ + Q h with F from central differences of f (not from the code's F)."""
    q_ab, q_w = 2e-3, 5e-4
    x, p = _one_step(0.0, h, 1e30, q_ab, q_w)
    f = _numerical_jacobian(_X, h)
    np.testing.assert_allclose(x, _transition(_X, h), rtol=0, atol=1e-12)
    expected = f @ _P @ f.T + np.diag([q_ab, q_ab, q_w]) * h
    np.testing.assert_allclose(p, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(p, p.T, rtol=0, atol=1e-15)


def test_a_sample_updates_as_the_textbook_kalman_filter():
    """x⁺ = x⁻ + K (y − H x⁻), P⁺ = (I − K H) P⁻ with H = [1, 0, 0], K = P⁻Hᵀ/(H P⁻ Hᵀ + r),
    computed with numpy from the predicted x⁻, P⁻ (finite-difference F)."""
    h, r, q_ab, q_w, y = 0.1, 0.01**2, 1e-3, 2e-4, 0.37
    x, p = _one_step(y, h, r, q_ab, q_w)
    f = _numerical_jacobian(_X, h)
    x_pred = _transition(_X, h)
    p_pred = f @ _P @ f.T + np.diag([q_ab, q_ab, q_w]) * h
    hm = np.array([[1.0, 0.0, 0.0]])
    k = p_pred @ hm.T / (hm @ p_pred @ hm.T + r)
    np.testing.assert_allclose(x, x_pred + (k * (y - x_pred[0])).ravel(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(p, (np.eye(3) - k @ hm) @ p_pred, rtol=0, atol=1e-9)


def test_the_tuning_is_rate_squared_times_the_horizon():
    """q = rate²·τ (EstimatorParams.from_noise): q_ab = Ȧ²τ, q_ω = (2π Ṫ/T²)² τ, with τ one
    period by default or the given time constant; σ² floored at 1e-10."""
    sigma, period, t_rate, a_rate = 0.02, 4.0, 0.01, 0.004
    for tau, kwargs in ((period, {}), (1.5, {"time_constant": 1.5})):
        p = EstimatorParams.from_noise(sigma, period, period_rate=t_rate,
                                       amplitude_rate=a_rate, **kwargs)
        assert p.r == pytest.approx(sigma**2, rel=1e-15)
        assert p.q_ab == pytest.approx(a_rate**2 * tau, rel=1e-15)
        assert p.q_w == pytest.approx((2 * math.pi * t_rate / period**2) ** 2 * tau, rel=1e-15)
    assert EstimatorParams.from_noise(0.0, period).r == 1e-10
