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
