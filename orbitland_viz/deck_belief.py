"""The deck's heave as the controller believes it, at every control step (docs/deck.md).

The deck's motion never depends on the vehicle, so what the controller believes of it at
step k, from the measurements up to t_k, can be computed before the loop runs: a table
the loop reads row by row (:mod:`orbitland_viz.loop.deck_heave`). Each row k holds

- :data:`HEAVE`, :data:`RATE`, :data:`ACCELERATION`: the believed λ_z, λ̇_z, λ̈_z;
- :data:`TO_CREST`: the time from t_k to the next crest of the believed heave, s (the
  touchdown moment of ``phase-locked``: the top of the heave, where the deck's vertical
  speed is zero);
- :data:`TRUTH`: the deck's true heave, which judges the touchdown (never read by the
  controller).

Without ``estimation`` the controller flies the deck it was designed for: the start
values, no drift (as along x). With ``estimation.enabled`` it sees only noisy heave
samples (σ = ``estimation.measurement_noise`` at ``estimation.measurement_rate``, a noise
stream of its own) and believes the estimate of the filter of
:mod:`orbitland_viz.plate_estimator`, propagated between samples: φ̂_z(t) = φ̂_j + ω̂_j(t − t_j).
Row k uses only samples taken at or before t_k (tested).
"""

from __future__ import annotations

import math

import numpy as np

from . import deck_motion
from .plate_estimator import EstimatorParams, filter_series
from .scenario import Scenario

HEAVE, RATE, ACCELERATION, TO_CREST, TRUTH = range(5)
COLUMNS = 5
#: seeds the heave sensor's noise next to noise.seed (the x sensor uses 13)
HEAVE_STREAM = 17
#: grid of one period on which the nominal heave's crest is found, then refined
CREST_SAMPLES = 4096


def table(scenario: Scenario) -> np.ndarray:
    """(n_steps + 1, COLUMNS): the believed heave and the truth at every control step;
    (0, COLUMNS) when the deck does not heave."""
    p = scenario.platform
    if not deck_motion.heaves(p):
        return np.zeros((0, COLUMNS))
    t = np.arange(scenario.n_steps + 1) / scenario.sim.control_rate
    out = np.empty((t.size, COLUMNS))
    out[:, TRUTH] = deck_motion.heave(p, t).position
    if scenario.estimation.enabled:
        _estimated(scenario, t, out)
    else:
        _nominal(p, t, out)
    return out


def crest_time(p) -> float:
    """The first crest of the nominal heave in [0, T), s: the grid's maximum refined by a
    parabola through its neighbours."""
    n = CREST_SAMPLES
    h = p.period / n
    t = np.arange(n) * h
    z = deck_motion.axis(deck_motion._still(p), t, p.amplitude_z, p.phase_z,
                         p.harmonics_z).position
    i = int(np.argmax(z))
    zm, z0, zp = z[i - 1], z[i], z[(i + 1) % n]
    den = zm - 2 * z0 + zp
    shift = 0.5 * (zm - zp) / den if den != 0.0 else 0.0
    return float(((i + shift) * h) % p.period)


def _nominal(p, t: np.ndarray, out: np.ndarray) -> None:
    ax = deck_motion.axis(deck_motion._still(p), t, p.amplitude_z, p.phase_z, p.harmonics_z)
    out[:, HEAVE], out[:, RATE], out[:, ACCELERATION] = ax
    out[:, TO_CREST] = (crest_time(p) - t) % p.period


def samples(scenario: Scenario) -> tuple[np.ndarray, float]:
    """(samples, h): the heave sensor's λ_z*(t_j) + n_j, t_j = j·h, over the task."""
    e = scenario.estimation
    h = 1.0 / e.measurement_rate
    n = math.floor(scenario.task.duration / h + 1e-9) + 1
    z = deck_motion.heave(scenario.platform, np.arange(n) * h).position
    rng = np.random.default_rng([scenario.noise.seed, HEAVE_STREAM])
    return z + e.measurement_noise * rng.standard_normal(n), h


def _estimated(scenario: Scenario, t: np.ndarray, out: np.ndarray) -> None:
    p, e = scenario.platform, scenario.estimation
    ys, h = samples(scenario)
    period0 = p.period * (1.0 + e.initial_period_error)
    est = filter_series(ys, h, p.amplitude_z * (1.0 + e.initial_amplitude_error), period0,
                        p.phase_z + e.initial_phase_error,
                        EstimatorParams.from_noise(e.measurement_noise, period0))
    # the last sample taken at or before each step (causal), as plate_belief does
    j = np.minimum(np.floor(t / h + 1e-9).astype(int), ys.size - 1)
    amp, omega = est[j, 0], 2 * np.pi / est[j, 1]
    phase = est[j, 2] + omega * (t - j * h)
    out[:, HEAVE] = amp * np.sin(phase)
    out[:, RATE] = amp * omega * np.cos(phase)
    out[:, ACCELERATION] = -omega * omega * out[:, HEAVE]
    out[:, TO_CREST] = ((0.5 * np.pi - phase) % (2 * np.pi)) / omega
