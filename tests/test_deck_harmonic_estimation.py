"""Harmonics with estimation (issue 28, docs/deck.md §2 "Harmonics known only through
their samples"): the constraint the vehicle flies follows the estimate by the exact
scaling law of the inverse design, the heave's belief estimates its harmonics, and the
closed loop lands on a drifting harmonic plate that the paper's controller misses."""

from __future__ import annotations

import math

import numpy as np
import pytest

import orbitland_viz as ov
from orbitland_viz import deck_belief, deck_motion, estimation, inverse_constraint
from orbitland_viz.loop import build
from orbitland_viz.loop import constraint_shape as cs
from orbitland_viz.scenario import G, Platform

ROWS = ((3, 0.05, 3 * math.pi / 4 + math.pi),)


def _shape(p: Platform):
    return build.shape(inverse_constraint.for_platform(p))


@pytest.mark.parametrize("alpha, period", [(1.3, 4.4), (0.7, 5.6)])
def test_the_scaled_constraint_is_the_inverse_design_of_the_scaled_plate(alpha, period):
    """The design's shape scaled by α = Â/A_λ and β = (T/T̂)² (constraint_shape.scaled)
    against the inverse design made afresh for the plate of amplitude αA_λ (every A_k
    scaled with it) and period T̂: s, s′, s″, h, q and the continuation past the edges
    agree to 1e-7 of their scale, and so do the vehicle's orbital phase and I's h."""
    p = Platform(harmonics=ROWS)
    shape, series = _shape(p)
    scaled = cs.scaled(shape, alpha, (p.period / period) ** 2)
    q = Platform(amplitude=alpha * p.amplitude, period=period,
                 harmonics=estimation.scaled_harmonics(p, alpha * p.amplitude))
    fresh, fresh_series = _shape(q)
    assert not math.isclose(fresh.radius, shape.radius)         # a different orbit
    # inside the orbit and past its edges (off the edges themselves, where f″ of the C¹
    # continuation jumps)
    lam = np.linspace(q.amplitude * -1.6, q.amplitude * 1.6, 33) + 1.3e-3
    for x in lam:
        a, b = cs.at(scaled, series, x), cs.at(fresh, fresh_series, x)
        np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9)
        ta = cs.tilt_terms(scaled, a, 1.1, G)
        tb = cs.tilt_terms(fresh, b, 1.1, G)
        np.testing.assert_allclose(ta, tb, rtol=1e-7, atol=1e-9)
        if abs(x) < 0.9 * q.amplitude:
            va = cs.vehicle_phase(scaled, series, a, x, 0.3, 1.0)[0]
            vb = cs.vehicle_phase(fresh, fresh_series, b, x, 0.3, 1.0)[0]
            assert va == pytest.approx(vb, abs=1e-7)


def test_the_heave_belief_estimates_its_harmonics():
    """A heave with a third harmonic, known only by its noisy samples, the first guess 10 %
    off in T and A: after 30 s the believed heave, rate and the time to the next crest match
    the true deck's (closed form, deck_motion) within 1.5 cm, 5 cm/s and 0.1 s; the sine's
    belief on the same samples (the harmonic dropped) is off by more than half the
    harmonic's amplitude, and more than twice as far."""
    rows = ((3, 0.06, 0.4),)
    est = ov.Estimation(enabled=True, initial_period_error=0.1, initial_amplitude_error=0.1)
    plat = Platform(amplitude_z=0.3, phase_z=0.5, harmonics_z=rows)
    s = ov.Scenario(platform=plat, estimation=est, task=ov.Task(duration=40.0),
                    initial_state=ov.InitialState(z=-3.0))
    tab = deck_belief.table(s)
    t = np.arange(tab.shape[0]) / s.sim.control_rate
    late = t >= 30.0
    truth = deck_motion.heave(plat, t)
    miss = np.max(np.abs(tab[late, deck_belief.HEAVE] - truth.position[late]))
    assert miss < 0.015
    assert np.max(np.abs(tab[late, deck_belief.RATE] - truth.velocity[late])) < 0.05
    # the true crest: H(ψ) = 0.3 sin(ψ + 0.5) + 0.06 sin(3ψ + 0.4) at its maximum
    psi = np.linspace(0.0, 2 * math.pi, 200001)
    crest = psi[np.argmax(0.3 * np.sin(psi + 0.5) + 0.06 * np.sin(3 * psi + 0.4))]
    w = 2 * math.pi / plat.period
    to_crest = ((crest - w * t) % (2 * math.pi)) / w
    err = (tab[late, deck_belief.TO_CREST] - to_crest[late] + 0.5 * plat.period) % plat.period
    assert np.max(np.abs(err - 0.5 * plat.period)) < 0.1
    sine = ov.Scenario(platform=Platform(amplitude_z=0.3, phase_z=0.5), estimation=est,
                       task=s.task, initial_state=s.initial_state)
    # the sine's filter on the same samples of the harmonic deck
    ys, _ = deck_belief.samples(s)
    orig = deck_belief.samples
    try:
        deck_belief.samples = lambda scn: (ys, 1.0 / est.measurement_rate)
        blind = deck_belief.table(sine)
    finally:
        deck_belief.samples = orig
    blind_miss = np.max(np.abs(blind[late, deck_belief.HEAVE] - truth.position[late]))
    assert blind_miss > 0.03 and blind_miss > 2 * miss


def test_phase_locked_lands_on_a_drifting_harmonic_plate_it_knows_only_by_its_samples(
        monkeypatch):
    """A_3 = 10 % of A_λ, the period drifting by 0.01 s/s over 50 s: with estimation the
    vehicle flies the estimated fundamental, harmonic and constraint and lands within 2 cm
    of the centre; the paper's controller, designed for the start values and never told,
    misses the plate (it touches down where the start values put it, 78 cm off).

    The design family is coarsened to its 2 × 2 corners (25 % in T, 100 % in A) to keep
    the test at 4 designs instead of 20; with the default grid it lands 0.2 cm off."""
    monkeypatch.setattr(estimation, "FAMILY_PERIOD_STEP", 0.25)
    monkeypatch.setattr(estimation, "FAMILY_AMPLITUDE_STEP", 1.0)
    base = ov.Scenario(platform=Platform(harmonics=ROWS, period_rate=0.01),
                       control=ov.Control(landing="phase-locked"), task=ov.Task(duration=50.0))
    told = ov.run(base.replace(estimation=ov.Estimation(enabled=True)))
    blind = ov.run(base)
    td = told.metrics.touchdown
    assert td.landed and math.hypot(td.offset_x, td.offset_y) < 0.02
    assert blind.metrics.touchdown is not None and not blind.metrics.touchdown.landed
    k = int(np.searchsorted(told.t, told.metrics.touchdown.time))
    truth = estimation.truth(base, told.t[k:k + 1])[0]
    a_hat, t_hat, _ = told.platform_estimate[k]
    # T̂ lags the drifting period by about 4 s of drift (docs/estimation.md: 36 ms)
    assert -0.06 < t_hat - truth[1] < 0.0
    assert a_hat == pytest.approx(truth[0], abs=0.01)


def _sideways(**est) -> ov.Scenario:
    return ov.Scenario(
        platform=Platform(amplitude_y=0.2, phase_y=0.7, harmonics_y=((3, 0.03, 0.5),),
                          harmonics_z=((2, 0.03, 0.2),), amplitude_z=0.2,
                          harmonics=ROWS, amplitude_rate=0.004),
        control=ov.Control(lateral="stabilized", landing="phase-locked"),
        task=ov.Task(duration=60.0, landing_altitude=1.0), initial_state=ov.InitialState(z=-2.5),
        estimation=ov.Estimation(enabled=True, **est))


def test_the_sideways_belief_estimates_the_lateral_harmonics_relative_to_x():
    """With the lateral axis, y is known only by its own samples (lateral_belief): from a
    guess 20 % off in amplitude and 0.3 rad in phase, under the drift that scales every
    amplitude (Ȧ = 0.004 m/s), the λ_y* the feed-forward reads at x's phase (A_y, ϑ_y and
    the third harmonic, each relative to x's fundamental) is within 2.5 cm of the truth
    after 30 s; the scenario's fixed A_y and rows (what the lateral axis flew before) are
    off by more than 5 cm."""
    from orbitland_viz import lateral_belief
    s = _sideways(initial_amplitude_error=0.2, initial_phase_error=0.3)
    tab = lateral_belief.table(s)
    t = np.arange(tab.shape[0]) / s.sim.control_rate
    w = s.platform.omega
    believed = (tab[:, 0] * np.sin(w * t + tab[:, 1])
                + tab[:, 2] * np.sin(3 * w * t + tab[:, 3]))
    truth = deck_motion.true_y(s, t).position
    fixed = 0.2 * np.sin(w * t + 0.7) + 0.03 * np.sin(3 * w * t + 0.5)
    late = t >= 30.0
    assert np.max(np.abs(believed - truth)[late]) < 0.025
    assert np.max(np.abs(fixed - truth)[late]) > 0.05
    # causal: later samples change no earlier row
    ys, h = lateral_belief.samples(s)
    orig = lateral_belief.samples
    try:
        lateral_belief.samples = lambda scn: (np.where(np.arange(ys.size) * h > 20.0, 0.0, ys),
                                              h)
        cut = lateral_belief.table(s)
    finally:
        lateral_belief.samples = orig
    early = t <= 20.0
    np.testing.assert_array_equal(cut[early], tab[early])
    assert not np.array_equal(cut[~early], tab[~early])


def test_harmonics_on_every_axis_with_drift_and_estimation_land(monkeypatch):
    """Harmonics along x, sideways and in heave, every amplitude drifting, the plate known
    only by its samples: phase-locked lands within 2 cm of the centre on both axes (the
    family coarsened to 2 × 2 as above)."""
    monkeypatch.setattr(estimation, "FAMILY_PERIOD_STEP", 0.25)
    monkeypatch.setattr(estimation, "FAMILY_AMPLITUDE_STEP", 1.0)
    td = ov.run(_sideways()).metrics.touchdown
    assert td.landed and abs(td.offset_x) < 0.02 and abs(td.offset_y) < 0.02
