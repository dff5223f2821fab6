"""The plate estimator with harmonics (issue 28, docs/deck.md): on known multi-harmonic
signals it converges to the true amplitudes and phases of the closed form; its prediction
is the linearization of the exact map (finite differences); its update is the textbook
Kalman filter; the shape's offsets are the estimated ratios less the designed ones."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orbitland_viz import plate_estimator as pe
from orbitland_viz.plate_estimator import EstimatorParams, filter_harmonic_series

H = 1.0 / 50.0
A, T, PH = 0.5, 5.0, math.pi / 4
W = 2 * math.pi / T
ROWS = ((2, 0.06, 0.9), (3, 0.04, -2.0))


def _signal(t, amp=A, rows=ROWS):
    y = amp * np.sin(W * t + PH)
    for k, a_k, ph_k in rows:
        y = y + a_k * np.sin(k * W * t + ph_k)
    return y


def _wrap(x):
    return (x + math.pi) % (2 * math.pi) - math.pi


def _errors(out, t, rows=ROWS, amp=A):
    """(N, 3 + 2m) estimate − closed form: Â, T̂, φ̂, then Â_k, φ̂_k (phases wrapped)."""
    err = np.empty_like(out)
    err[:, 0] = out[:, 0] - amp
    err[:, 1] = out[:, 1] - T
    err[:, 2] = _wrap(out[:, 2] - (W * t + PH))
    for i, (k, a_k, ph_k) in enumerate(rows):
        err[:, 3 + 2 * i] = out[:, 3 + 2 * i] - a_k
        err[:, 4 + 2 * i] = _wrap(out[:, 4 + 2 * i] - (k * W * t + ph_k))
    return err


def test_the_exact_guess_of_a_noise_free_sum_stays_exact():
    t = np.arange(0.0, 30.0, H)
    out = filter_harmonic_series(_signal(t), H, A, T, PH, ROWS,
                                 EstimatorParams.from_noise(0.0, T))
    assert np.max(np.abs(_errors(out, t))) < 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_converges_to_the_true_amplitudes_and_phases_under_noise(seed):
    """1 cm noise at 50 Hz; the first guess 15 % off in T, 20 % in A, 0.3 rad in phase and
    the harmonics guessed at zero. Over the last 10 s of 30 s (after 4 periods) the RMS
    errors against the closed form: every amplitude within 4 mm, T within 8 ms, the
    fundamental's phase within 0.012 rad and each harmonic's within 0.1 rad (σ_A/A_k with
    A_3 = 4 cm); the largest errors within 1.2 cm, 30 ms and 0.04 rad (measured over 12
    seeds: 2.4 mm, 4.2 ms, 6.7 mrad, 0.04 and 0.06 rad RMS)."""
    t = np.arange(0.0, 30.0, H)
    y = _signal(t) + 0.01 * np.random.default_rng(seed).standard_normal(t.size)
    guess = [(k, 0.0, 0.0) for k, _, _ in ROWS]
    out = filter_harmonic_series(y, H, 1.2 * A, 1.15 * T, PH + 0.3, guess,
                                 EstimatorParams.from_noise(0.01, 1.15 * T))
    late = _errors(out, t)[t >= 20.0]
    rms, err = np.sqrt(np.mean(late**2, axis=0)), np.abs(late)
    assert rms[0] < 4e-3 and rms[1] < 8e-3 and rms[2] < 0.012
    assert err[:, 0].max() < 0.012 and err[:, 1].max() < 0.03 and err[:, 2].max() < 0.04
    for i in range(len(ROWS)):
        assert rms[3 + 2 * i] < 4e-3 and err[:, 3 + 2 * i].max() < 0.012
        assert rms[4 + 2 * i] < 0.1
    # and the sine's filter, blind to the harmonics, does worse on the fundamental's phase
    sine = pe.filter_series(y, H, 1.2 * A, 1.15 * T, PH + 0.3,
                            EstimatorParams.from_noise(0.01, 1.15 * T))
    sine_err = np.abs(_wrap(sine[:, 2] - (W * t + PH))[t >= 20.0])
    assert sine_err.max() > 3 * err[:, 2].max()


def test_a_growing_sea_scales_every_amplitude_and_the_filter_follows():
    """Every amplitude drifts together (e(t) = 1 + Ȧt/A_λ, docs/deck.md), Ȧ = 0.004 m/s
    over 60 s. Over the last 10 s the fundamental's amplitude lags A(t) (the mean error is
    negative) by less than one period's drift T·Ȧ = 2 cm, each harmonic's mean error is
    within its own period's drift T·Ȧ·A_k/A_λ + 2 mm, and the phase stays within 0.03 rad
    (measured over 6 seeds: a lag of 6-7 mm, harmonics within 1.8 mm, 0.018 rad)."""
    t = np.arange(0.0, 60.0, H)
    env = 1.0 + 0.004 * t / A
    y = env * _signal(t) + 0.01 * np.random.default_rng(5).standard_normal(t.size)
    out = filter_harmonic_series(y, H, A, T, PH, ROWS, EstimatorParams.from_noise(0.01, T))
    last = t >= 50.0
    lag = float(np.mean(out[last, 0] - A * env[last]))
    assert -T * 0.004 < lag < 0.0
    for i, (_, a_k, _) in enumerate(ROWS):
        mean = float(np.mean(out[last, 3 + 2 * i] - a_k * env[last]))
        assert abs(mean) < T * 0.004 * a_k / A + 2e-3
    assert np.max(np.abs(_wrap(out[last, 2] - (W * t[last] + PH)))) < 0.03


# --- one step against an independent EKF ---------------------------------------------------

_ORDERS = (1.0, 2.0, 3.0)
_N = 3 + 2 * (len(_ORDERS) - 1)


def _pairs(x):
    """The (index of a, order k) of each oscillator of the state [a, b, ω, a_2, b_2, …]."""
    return [(0 if i == 0 else 1 + 2 * i, k) for i, k in enumerate(_ORDERS)]


def _transition(x, h):
    out = x.copy()
    w = x[2]
    for ia, k in _pairs(x):
        c, s = math.cos(k * w * h), math.sin(k * w * h)
        out[ia], out[ia + 1] = x[ia] * c + x[ia + 1] * s, -x[ia] * s + x[ia + 1] * c
    return out


def _numerical_jacobian(x, h, d=1e-6):
    return np.array([(_transition(x + d * e, h) - _transition(x - d * e, h)) / (2 * d)
                     for e in np.eye(_N)]).T


_X = np.array([0.31, -0.42, 1.7, 0.05, -0.02, -0.01, 0.03])
_RNG = np.random.default_rng(7)
_L = _RNG.normal(0.0, 0.1, (_N, _N))
_P = _L @ _L.T + 0.01 * np.eye(_N)
_ROWS = np.array([[2.0, 0.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0, 0.0]])


def _one_step(y, h, r, q_ab, q_w):
    est = np.empty(pe.harmonic_size(2))
    est[:_N] = _X
    est[_N:_N + _N * _N] = _P.ravel()
    pe.step_harmonic(est, _ROWS, y, h, r, q_ab, q_w)
    return est[:_N].copy(), est[_N:_N + _N * _N].reshape(_N, _N).copy()


def _q(h, q_ab, q_w):
    q = np.full(_N, q_ab)
    q[2] = q_w
    return np.diag(q) * h


@pytest.mark.parametrize("h", [0.02, 0.3])
def test_the_prediction_is_the_linearization_of_finite_differences(h):
    """A sample of no weight (r huge): x⁻ = f(x), P⁻ = F P Fᵀ + Q h, F from central
    differences of the exact map (not from the code's F)."""
    q_ab, q_w = 2e-3, 5e-4
    x, p = _one_step(0.0, h, 1e30, q_ab, q_w)
    f = _numerical_jacobian(_X, h)
    np.testing.assert_allclose(x, _transition(_X, h), rtol=0, atol=1e-12)
    np.testing.assert_allclose(p, f @ _P @ f.T + _q(h, q_ab, q_w), rtol=0, atol=1e-9)
    np.testing.assert_allclose(p, p.T, rtol=0, atol=1e-15)


def test_a_sample_updates_as_the_textbook_kalman_filter():
    """y = a + a_2 + a_3 + n: H = [1, 0, 0, 1, 0, 1, 0], K = P⁻Hᵀ/(HP⁻Hᵀ + r)."""
    h, r, q_ab, q_w, y = 0.1, 0.01**2, 1e-3, 2e-4, 0.37
    x, p = _one_step(y, h, r, q_ab, q_w)
    f = _numerical_jacobian(_X, h)
    x_pred = _transition(_X, h)
    p_pred = f @ _P @ f.T + _q(h, q_ab, q_w)
    hm = np.zeros((1, _N))
    hm[0, [0, 3, 5]] = 1.0
    k = p_pred @ hm.T / (hm @ p_pred @ hm.T + r)
    np.testing.assert_allclose(x, x_pred + (k * (y - (hm @ x_pred)[0])).ravel(), rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(p, (np.eye(_N) - k @ hm) @ p_pred, rtol=0, atol=1e-9)


def test_the_sine_filter_is_the_harmonic_one_without_harmonics():
    """With no rows the generic step computes what the sine's unrolled step computes."""
    x3, p3 = _X[:3], _P[:3, :3]
    sine = np.empty(pe.STATE_SIZE)
    gen = np.empty(pe.harmonic_size(0))
    sine[:3], sine[3:] = x3, p3.ravel()
    gen[:3], gen[3:12] = x3, p3.ravel()
    for y in (0.1, -0.2, 0.3):
        pe.step(sine, y, 0.05, 1e-4, 1e-3, 1e-4)
        pe.step_harmonic(gen, np.zeros((0, 5)), y, 0.05, 1e-4, 1e-3, 1e-4)
    np.testing.assert_allclose(gen[:12], sine, rtol=0, atol=1e-13)


def _state(scale, phi, ratios):
    """A filter state of the plate of fundamental scale·A at phase φ whose harmonic k has
    the complex ratio ``ratios[i]`` = ρ_k e^{iχ_k}: z_k = scale·A·ratio·e^{ikφ}."""
    z = [scale * A * np.exp(1j * phi)] + [scale * A * c * np.exp(1j * k * phi)
                                          for (k, _, _), c in zip(ROWS, ratios, strict=True)]
    est = np.zeros(pe.harmonic_size(len(ROWS)))
    est[[0, 3, 5]], est[[1, 4, 6]] = np.imag(z), np.real(z)
    return est


def _designed():
    return np.array([(a / A) * np.exp(1j * (ph - k * PH)) for k, a, ph in ROWS])


def _shape_rows(c):
    return np.array([[k, 0, 0, ci.real, ci.imag] for (k, _, _), ci in zip(ROWS, c,
                                                                          strict=True)])


def test_the_shape_offsets_are_the_estimated_ratios_less_the_designed():
    """δc_k = z_k e^{−ikφ̂}/Â − c_k: zero for the designed shape at any scale and phase (a
    plate scaled or shifted in time keeps its shape), the perturbation itself for a state
    whose ratios differ by a known δ, cut to max(SHAPE_TRUST·|c_k|, floor) past it, and
    followed through the low-pass out ← out + g(δc − out) from the guess (out = 0)."""
    c = _designed()
    rows = _shape_rows(c)
    out = np.zeros(4)
    for scale, phi in ((1.0, PH), (1.3, 1.234), (0.7, -2.9)):
        pe.shape_offsets(_state(scale, phi, c), rows, 1.0, out)
        np.testing.assert_allclose(out, 0.0, atol=1e-15)
    delta = np.array([0.01 - 0.02j, -0.015 + 0.005j])
    pe.shape_offsets(_state(1.3, 1.234, c + delta), rows, 1.0, out)
    np.testing.assert_allclose(out, np.column_stack([delta.real, delta.imag]).ravel(),
                               rtol=0, atol=1e-14)
    # past the trust region: the direction kept, the length cut
    far = np.array([3.0 * c[0], -0.5 * c[1]])
    pe.shape_offsets(_state(1.0, 0.3, c + far), rows, 1.0, out)
    lim = np.maximum(pe.SHAPE_TRUST * np.abs(c), pe.SHAPE_TRUST_FLOOR)
    got = out[0::2] + 1j * out[1::2]
    np.testing.assert_allclose(np.abs(got), np.minimum(np.abs(far), lim), rtol=1e-12)
    np.testing.assert_allclose(np.angle(got), np.angle(far), atol=1e-12)
    # the low-pass: n steps of gain g from zero reach δ(1 − (1 − g)ⁿ)
    out[:] = 0.0
    g, n = 0.01, 150
    for _ in range(n):
        pe.shape_offsets(_state(1.3, 1.234, c + delta), rows, g, out)
    np.testing.assert_allclose(out, np.column_stack([delta.real, delta.imag]).ravel()
                               * (1.0 - (1.0 - g) ** n), rtol=1e-12)
