"""The quiescent-period predictor: exact on multi-harmonic signals, causal, and on a
sea-state deck its quiet windows are quieter than the rest."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orbitland_viz import quiescence, sea_state
from orbitland_viz.quiescence import QuietLimits, predict_quiet
from orbitland_viz.sea_state import Sea

# (amplitude, ω, phase) of heave (m), roll and pitch (rad)
HEAVE = [(0.3, 0.6, 0.2), (0.1, 0.9, 1.0), (0.05, 1.3, 1.6)]
ROLL = [(0.03, 0.7, 0.0), (0.01, 1.1, 2.0)]
PITCH = [(0.02, 0.8, 2.1), (0.005, 1.7, 0.0)]


def _sines(rows, t):
    x = sum(a * np.sin(w * t + p) for a, w, p in rows)
    v = sum(a * w * np.cos(w * t + p) for a, w, p in rows)
    return x, v


def _harmonic_samples(dt=0.01, duration=200.0):
    t = np.arange(0.0, duration, dt)
    return t, np.column_stack([_sines(HEAVE, t)[0], _sines(ROLL, t)[0], _sines(PITCH, t)[0]])


def test_a_multi_harmonic_deck_is_forecast_exactly():
    """Noise-free sums of sinusoids obey an order-2m recurrence: the forecast over the
    horizon matches the signal to round-off; the rate to the five-point stencil's
    (ωΔ)⁴/30 (Δ = 0.25 s, ω ≤ 1.3 rad/s: below 4·10⁻⁴ of the rate)."""
    _, x = _harmonic_samples()
    times = np.array([90.0, 131.37, 199.5])
    p = predict_quiet(x, 0.01, times, horizon=5.0)
    assert p.available.all()
    when = p.anchor[:, None] + p.offsets[None, :]
    assert np.all(p.anchor <= times) and np.all(times - p.anchor < 0.25)
    assert np.all(when[:, -1] >= times + 5.0)
    heave, rate = _sines(HEAVE, when)
    roll, pitch = _sines(ROLL, when)[0], _sines(PITCH, when)[0]
    assert np.abs(p.heave - heave).max() < 1e-7
    assert np.abs(p.roll - roll).max() < 1e-8
    assert np.abs(p.pitch - pitch).max() < 1e-8
    assert np.abs(p.heave_rate - rate).max() < 4e-4 * np.abs(rate).max()
    np.testing.assert_allclose(p.tilt, np.arccos(np.cos(roll) * np.cos(pitch)), atol=1e-8)
    # the window's peaks are the maxima over the points in [t, t + horizon]
    inside = (when >= times[:, None]) & (when <= times[:, None] + 5.0 + 1e-9)
    np.testing.assert_array_equal(p.in_window, inside)
    np.testing.assert_allclose(p.peak_heave_rate,
                               np.where(inside, np.abs(rate), 0).max(axis=1), rtol=1e-3)


def test_quiet_is_both_limits_over_the_whole_window():
    _, x = _harmonic_samples()
    times = np.arange(100.0, 190.0, 0.5)
    loose = predict_quiet(x, 0.01, times, 4.0, QuietLimits(heave_rate=10.0, tilt=1.0))
    assert loose.quiet.all()
    rate_cap = float(np.percentile(loose.peak_heave_rate, 40))
    tilt_cap = float(np.percentile(loose.peak_tilt, 60))
    p = predict_quiet(x, 0.01, times, 4.0, QuietLimits(heave_rate=rate_cap, tilt=tilt_cap))
    expect = (p.peak_heave_rate <= rate_cap) & (p.peak_tilt <= tilt_cap)
    np.testing.assert_array_equal(p.quiet, expect)
    assert 0 < p.quiet.sum() < times.size
    rate_only = predict_quiet(x, 0.01, times, 4.0, QuietLimits(heave_rate=rate_cap, tilt=1.0))
    assert rate_only.quiet.sum() > p.quiet.sum()   # the tilt limit removes some windows


def test_the_predictor_is_causal():
    """Samples after t change no output of a query at or before t."""
    _, x = _harmonic_samples()
    times = np.array([80.0, 120.0, 150.0, 150.004, 170.0])
    cut = 150.004
    junk = x.copy()
    later = np.arange(x.shape[0]) * 0.01 > cut
    junk[later] = np.random.default_rng(0).standard_normal((later.sum(), 3))
    a = predict_quiet(x, 0.01, times, 4.0)
    b = predict_quiet(junk, 0.01, times, 4.0)
    early = times <= cut
    for name in ("heave", "heave_rate", "roll", "pitch", "tilt", "peak_heave_rate",
                 "peak_tilt", "quiet"):
        np.testing.assert_array_equal(getattr(a, name)[early], getattr(b, name)[early])
        if name != "quiet":   # (both may well say "not quiet")
            assert not np.array_equal(getattr(a, name)[~early], getattr(b, name)[~early]), name


def test_the_fit_forgets_what_is_older_than_its_window():
    """With window W and p lags at step Δ the fit's oldest sample is W + p·Δ − Δ before
    the anchor: changing that one changes the forecast, the one before it does not (on
    noisy samples, where every row of the fit counts)."""
    _, x = _harmonic_samples()
    x = x + 1e-3 * np.random.default_rng(2).standard_normal(x.shape)
    t_q, window, order, step = 150.0, 60.0, 40, 0.25
    oldest = t_q - window - (order - 1) * step
    base = predict_quiet(x, 0.01, [t_q], 4.0, window=window, order=order)
    for when, changes in ((oldest, True), (oldest - step, False)):
        y = x.copy()
        y[round(when / 0.01)] += 0.05
        p = predict_quiet(y, 0.01, [t_q], 4.0, window=window, order=order)
        assert (np.abs(p.heave - base.heave).max() > 1e-9) == changes, when


def test_too_few_samples_are_not_available():
    _, x = _harmonic_samples(duration=60.0)
    # 3·40 samples at 4 Hz: 30 s; the last model sample is at 59.75 s
    times = np.array([-1.0, 5.0, 29.0, 30.0, 59.0, 59.99, 60.0, 75.0])
    p = predict_quiet(x, 0.01, times, 4.0, QuietLimits(heave_rate=100.0, tilt=3.0))
    np.testing.assert_array_equal(p.available, [False, False, False, True, True, True,
                                                False, False])
    assert not p.quiet[~p.available].any() and np.isnan(p.heave[~p.available]).all()
    assert p.quiet[p.available].all()   # (the limits let every available window pass)


def test_bad_input_is_refused_by_name():
    _, x = _harmonic_samples(duration=40.0)
    with pytest.raises(ValueError, match="shape"):
        predict_quiet(x[:, :2], 0.01, [30.0])
    with pytest.raises(ValueError, match="horizon"):
        predict_quiet(x, 0.01, [30.0], horizon=0.0)
    with pytest.raises(ValueError, match="order"):
        predict_quiet(x, 0.01, [30.0], order=1)
    with pytest.raises(ValueError, match="finite"):
        predict_quiet(x, 0.01, [math.nan])
    with pytest.raises(ValueError, match=r"limits\.tilt"):
        QuietLimits(tilt=-1.0)


@pytest.mark.parametrize("vessel", ["patrol-30", "osv-60"])
def test_predicted_quiet_windows_are_quieter_on_a_sea_state_deck(vessel):
    """Sea state 4 from the bow quarter, measured at 100 Hz with noise (1 cm, 0.06°) from
    240 s before the task: the true heave-rate p95 over the windows predicted quiet is
    well below its p95 over all windows, and most of them truly are quiet."""
    sea = Sea(enabled=True, significant_height=1.88, peak_period=8.8, heading=150.0,
              vessel=vessel, seed=3)
    dt, horizon = 0.01, 4.0
    t = np.arange(-240.0, 604.0, dt)
    m = sea_state.deck_motion(sea, t)
    rng = np.random.default_rng(1)
    noise = rng.standard_normal((t.size, 3)) * [0.01, 1e-3, 1e-3]
    x = np.column_stack([m.heave, m.roll, m.pitch]) + noise
    times = np.arange(0.0, 600.0, 0.5)
    rate_limit = float(np.median(np.abs(m.heave_rate)))
    tilt = np.arccos(np.cos(m.roll) * np.cos(m.pitch))
    limits = QuietLimits(heave_rate=rate_limit, tilt=float(np.percentile(tilt, 90)))
    p = predict_quiet(x, dt, times, horizon, limits, start_time=-240.0)
    assert p.available.all()
    first = np.searchsorted(t, times - 1e-9)
    span = round(horizon / dt) + 1
    true_rate = np.array([np.abs(m.heave_rate[i:i + span]).max() for i in first])
    true_tilt = np.array([tilt[i:i + span].max() for i in first])
    truly_quiet = (true_rate <= limits.heave_rate) & (true_tilt <= limits.tilt)
    assert 0.05 < p.quiet.mean() < 0.5
    assert np.percentile(true_rate[p.quiet], 95) < 0.75 * np.percentile(true_rate, 95)
    # precision against the base rate of quiet windows
    assert truly_quiet[p.quiet].mean() > 2.0 * truly_quiet.mean()
    # and against as many random times
    pick = rng.choice(times.size, p.quiet.sum(), replace=False)
    assert np.median(true_rate[p.quiet]) < 0.7 * np.median(true_rate[pick])


def test_the_forecast_error_grows_with_the_lead_time_on_a_sea():
    """On a sea the forecast is good a second ahead and worse at the horizon (the stated
    skill of the defaults, docs/deck.md): heave RMS error / heave RMS."""
    sea = Sea(enabled=True, significant_height=1.88, peak_period=8.8, heading=150.0, seed=3)
    dt = 0.05
    t = np.arange(-240.0, 400.0, dt)
    m = sea_state.deck_motion(sea, t)
    x = np.column_stack([m.heave, m.roll, m.pitch])
    times = np.arange(0.0, 390.0, 1.0)
    p = predict_quiet(x, dt, times, 4.0, start_time=-240.0)
    truth = sea_state.deck_motion(sea, p.anchor[:, None] + p.offsets[None, :])
    err = np.sqrt(np.mean((p.heave - truth.heave) ** 2, axis=0)) / np.std(m.heave)
    one, four = round(1.0 / 0.25), round(4.0 / 0.25)
    assert err[0] < 1e-9 and err[one] < 0.2 and err[four] < 0.75 and err[four] > err[one]
    assert quiescence.QuietPrediction._fields[0] == "anchor"


def test_a_table_at_the_control_rate_is_the_model_rate_table():
    """Queries between two model samples share the anchor's forecast (only their windows
    differ), so a 1 kHz table over 60 s is the 4 Hz one, repeated, and as cheap."""
    _, x = _harmonic_samples(dt=0.001, duration=120.0)
    x = x + 1e-3 * np.random.default_rng(4).standard_normal(x.shape)
    dense_t = 60.0 + 0.001 * np.arange(60_000)
    dense = predict_quiet(x, 0.001, dense_t, 4.0)
    sparse = predict_quiet(x, 0.001, dense_t[::250], 4.0)
    np.testing.assert_array_equal(dense.heave[::250], sparse.heave)
    np.testing.assert_array_equal(dense.heave_rate[::250], sparse.heave_rate)
    np.testing.assert_array_equal(dense.anchor[:250], np.full(250, 60.0))
    # within a model step the forecast is the same, the window slides
    np.testing.assert_array_equal(dense.heave[1], dense.heave[0])
    assert dense.in_window[0, 0] and not dense.in_window[1, 0]   # t = 60 s, then 60.001 s
