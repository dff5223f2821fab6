"""The plate's sideways motion as the controller believes it, with ``estimation.enabled``
and the lateral axis (docs/deck.md §1b): estimated from its own noisy samples.

The lateral feed-forward (:mod:`orbitland_viz.loop.lateral_axis`) reads λ_y* at the
schedule's phase of x, A_y sin(ω t_s + ϑ_y) + Σ A_k sin(kω t_s + ϑ_k), with ω t_s the
x plate's phase less ϑ_λ. What it needs of y is therefore each term's amplitude and its
phase relative to x's fundamental: χ = φ̂_y − φ̂_x for the fundamental and
χ_k = φ̂_{y,k} − kφ̂_x for a harmonic, where φ̂ are the filters' phases now
(:mod:`orbitland_viz.plate_estimator`, one filter on the y samples with the harmonics of
``platform.harmonics_y``, and the x filter on the x samples the loop takes). As a row of
the table the loop reads, the phase is written as the one the scenario's field would hold,
ϑ_λ + χ (kϑ_λ + χ_k).

The sideways motion never depends on the vehicle, so the table is made before the loop,
one row per control step from the last sample taken at or before it (causal). Without
estimation, or without the lateral axis or a sideways motion, it is empty and the loop
reads the scenario's A_y, ϑ_y and rows.
"""

from __future__ import annotations

import numpy as np

from . import deck_motion, estimation
from .plate_estimator import EstimatorParams, filter_harmonic_series
from .scenario import Scenario

#: seeds the lateral sensor's noise next to noise.seed (x uses 13, the heave 17, a sea 19)
LATERAL_STREAM = 23
#: the columns: the fundamental's amplitude and phase, then each harmonic's
AMPLITUDE, PHASE = 0, 1


def estimated(scenario: Scenario) -> bool:
    """The lateral axis flies an estimated sideways motion."""
    p = scenario.platform
    return (scenario.estimation.enabled and scenario.control.lateral == "stabilized"
            and (p.amplitude_y > 0.0 or bool(p.harmonics_y)))


def samples(scenario: Scenario) -> tuple[np.ndarray, float]:
    """(samples, h): the lateral sensor's λ_y*(t_j) + n_j (the deck's y, with a sea's
    sway; :func:`orbitland_viz.estimation.sensor_samples`)."""
    return estimation.sensor_samples(
        scenario, lambda t: deck_motion.true_y(scenario, t).position, LATERAL_STREAM)


def table(scenario: Scenario) -> np.ndarray:
    """(n_steps + 1, 2 + 2m): per control step the believed (A_y, ϑ_y) and (A_k, ϑ_k) of
    each row of ``platform.harmonics_y``; (0, 2) when not :func:`estimated`."""
    if not estimated(scenario):
        return np.zeros((0, 2))
    p, e = scenario.platform, scenario.estimation
    a0, t0, ph0 = estimation.first_guess(scenario)
    prm = EstimatorParams.from_noise(e.measurement_noise, t0)
    xs, h = estimation.measurements(scenario)
    x_rows = estimation.first_guess_rows(p.harmonics, p.amplitude, p.phase, scenario)
    phase_x = filter_harmonic_series(xs, h, a0, t0, ph0, x_rows, prm)[:, 2]
    ys, _ = samples(scenario)
    y_rows = estimation.first_guess_rows(p.harmonics_y, p.amplitude_y, p.phase_y, scenario)
    amp_y0 = p.amplitude_y * (1.0 + e.initial_amplitude_error)
    est = filter_harmonic_series(ys, h, amp_y0, t0, p.phase_y + e.initial_phase_error,
                                 y_rows, prm)
    out = np.empty((est.shape[0], 2 + 2 * y_rows.shape[0]))
    out[:, AMPLITUDE] = est[:, 0]
    out[:, PHASE] = p.phase + est[:, 2] - phase_x
    for i, k in enumerate(y_rows[:, 0]):
        out[:, 2 + 2 * i] = est[:, 3 + 2 * i]
        out[:, 3 + 2 * i] = k * p.phase + est[:, 4 + 2 * i] - k * phase_x
    t = np.arange(scenario.n_steps + 1) / scenario.sim.control_rate
    j = np.minimum(np.floor(t / h + 1e-9).astype(int), est.shape[0] - 1)
    return np.ascontiguousarray(out[j])
