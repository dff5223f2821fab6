"""The Dryden gusts over an ensemble of seeds, from the first sample on (issue 33).

test_uncertainty checks one long series (its spectrum and variance, which the start
hardly touches). Here each seed gives a short series, and the ensemble of first samples
must already be the stationary process: zero mean, the variances σ_u², σ_v², σ_w² of
MIL-HDBK-1797 at every sample, and the covariance between samples a lag τ apart given by
the closed-form Dryden autocorrelations (independent of the filters in the code):

    R_u(τ) = σ_u² e^{−V|τ|/L_u},     R_v(τ) = σ_v² (1 − V|τ|/(2 L_v)) e^{−V|τ|/L_v}  (w too).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from orbitland_viz import dryden

N_SEEDS = 2000
DT = 0.5
ALTITUDE = 2.0
SIGMA = 0.8
AIRSPEED = 2.0
#: Four standard errors of a variance estimated from N_SEEDS Gaussian samples, relative.
TOL = 4 * math.sqrt(2 / N_SEEDS)


@pytest.fixture(scope="module")
def ensemble() -> np.ndarray:
    """(seeds, 3 samples at t = 0, 0.5, 1 s, x/y/z) with the mean wind along x."""
    return np.stack([dryden.gusts(3, DT, SIGMA, (AIRSPEED, 0.0, 0.0), ALTITUDE, seed=s)
                     for s in range(N_SEEDS)])


def _r_longitudinal(tau, sigma, length):
    return sigma**2 * math.exp(-AIRSPEED * abs(tau) / length)


def _r_lateral(tau, sigma, length):
    a = AIRSPEED * abs(tau) / length
    return sigma**2 * (1 - a / 2) * math.exp(-a)


def test_every_sample_from_the_first_has_the_stationary_variance_and_no_mean(ensemble):
    _, sig = dryden.scales(ALTITUDE, SIGMA)
    for k in range(ensemble.shape[1]):
        var = ensemble[:, k, :].var(axis=0)
        np.testing.assert_allclose(var, np.square(sig), rtol=TOL, err_msg=f"sample {k}")
        mean = ensemble[:, k, :].mean(axis=0)
        assert np.all(np.abs(mean) < 4 * np.asarray(sig) / math.sqrt(N_SEEDS)), (k, mean)


def test_samples_a_lag_apart_have_the_dryden_autocorrelation(ensemble):
    (lu, lv, lw), (su, sv, sw) = dryden.scales(ALTITUDE, SIGMA)
    expected = {0: (_r_longitudinal, su, lu), 1: (_r_lateral, sv, lv),
                2: (_r_lateral, sw, lw)}
    for col, (r, sigma, length) in expected.items():
        for j in (1, 2):                       # lags 0.5 s and 1 s from the first sample
            cov = float(np.mean(ensemble[:, 0, col] * ensemble[:, j, col]))
            want = r(j * DT, sigma, length)
            assert cov == pytest.approx(want, abs=TOL * sigma**2), (col, j, cov, want)
    # the three components are independent of one another
    for a, b in ((0, 1), (0, 2), (1, 2)):
        corr = np.corrcoef(ensemble[:, 0, a], ensemble[:, 0, b])[0, 1]
        assert abs(corr) < 4 / math.sqrt(N_SEEDS), (a, b, corr)


def test_u_lies_along_the_mean_wind_and_v_across_it():
    """The same seed with the wind along y instead of x: the gusts turn by 90° exactly
    (x' = −v, y' = u); the vertical one is unchanged."""
    along_x = dryden.gusts(50, DT, SIGMA, (AIRSPEED, 0.0, 0.0), ALTITUDE, seed=7)
    along_y = dryden.gusts(50, DT, SIGMA, (0.0, AIRSPEED, 0.0), ALTITUDE, seed=7)
    np.testing.assert_allclose(along_y[:, 0], -along_x[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(along_y[:, 1], along_x[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(along_y[:, 2], along_x[:, 2], rtol=0, atol=1e-12)


def test_the_heading_follows_the_wind_backwards_slow_and_still():
    """A wind along −x turns the gusts by 180°; one along y slower than V_MIN still turns
    them by 90°; no horizontal wind (or a vertical one) keeps u along x, as a wind along
    x at V_MIN does (the same airspeed, V_MIN)."""
    def g(wind):
        return dryden.gusts(40, DT, SIGMA, wind, ALTITUDE, seed=3)

    ref = g((dryden.V_MIN, 0.0, 0.0))
    np.testing.assert_allclose(g((-dryden.V_MIN, 0.0, 0.0))[:, :2], -ref[:, :2], atol=1e-12)
    slow_y = g((0.0, 0.5 * dryden.V_MIN, 0.0))
    np.testing.assert_allclose(slow_y[:, 0], -ref[:, 1], atol=1e-12)
    np.testing.assert_allclose(slow_y[:, 1], ref[:, 0], atol=1e-12)
    for still in ((0.0, 0.0, 0.0), (0.0, 0.0, 0.5)):
        np.testing.assert_allclose(g(still), ref, rtol=0, atol=0)


def test_a_single_sample_is_the_first_sample_of_a_longer_series():
    """One sample is a sample, not zero: u's first sample depends on its stationary start
    alone, which the generator draws first (v's and w's come after u's white noise)."""
    one = dryden.gusts(1, DT, SIGMA, (AIRSPEED, 0.0, 0.0), ALTITUDE, seed=11)
    five = dryden.gusts(5, DT, SIGMA, (AIRSPEED, 0.0, 0.0), ALTITUDE, seed=11)
    assert one.shape == (1, 3) and np.all(one != 0)
    assert one[0, 0] == five[0, 0]


def test_the_scales_above_the_low_altitude_clamp():
    """At h = 100 m (328 ft, inside 10-1000 ft): L_w = h, L_u = L_v = h/(0.177 + 0.000823 h)^1.2
    and σ_w = σ (0.177 + 0.000823 h)^0.4 with h in ft."""
    h_ft = 100.0 / 0.3048
    q = 0.177 + 0.000823 * h_ft
    (lu, lv, lw), (su, sv, sw) = dryden.scales(100.0, 0.6)
    assert lw == pytest.approx(100.0, rel=1e-12)
    assert lu == lv == pytest.approx(h_ft / q**1.2 * 0.3048, rel=1e-12)
    assert (su, sv) == (0.6, 0.6) and sw == pytest.approx(0.6 * q**0.4, rel=1e-12)
