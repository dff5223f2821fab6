"""The deck's heave as the controller believes it, at every control step (docs/deck.md).

The deck's motion never depends on the vehicle, so what the controller believes of it at
step k, from the measurements up to t_k, can be computed before the loop runs: a table
the loop reads row by row (:mod:`orbitland_viz.loop.deck_heave`). Each row k holds

- :data:`HEAVE`, :data:`RATE`, :data:`ACCELERATION`: the believed λ_z, λ̇_z, λ̈_z;
- :data:`TO_CREST`: the time from t_k to the next crest of the believed heave, s (the
  touchdown moment of ``phase-locked``: the top of the heave, where the deck's vertical
  speed is zero);
- :data:`TRUTH`: the deck's true heave, which judges the touchdown (never read by the
  controller);
- :data:`GO`: 1 when a final descent started at t_k is predicted to touch down inside a
  quiet window of the sea deck (:func:`go_horizon`; always 1 for a periodic heave, whose
  touchdown is timed at a crest instead).
- :data:`JERK`, :data:`SNAP`: the believed heave's third and fourth derivatives (a periodic
  heave; 0 on a sea deck), for the tilt that keeps the horizontal force level while the
  vehicle follows the heave (:func:`orbitland_viz.loop.deck_heave.tilt_factor`).

Without ``estimation`` the controller flies the deck it was designed for: the start
values, no drift (as along x). With ``estimation.enabled`` it sees only noisy heave
samples (σ = ``estimation.measurement_noise`` at ``estimation.measurement_rate``, a noise
stream of its own) and believes the estimate of the filter of
:mod:`orbitland_viz.plate_estimator`, propagated between samples: φ̂_z(t) = φ̂_j + ω̂_j(t − t_j).
With ``platform.harmonics_z`` the filter estimates the harmonics too
(:func:`~orbitland_viz.plate_estimator.filter_harmonic_series`): the belief is their sum,
each term propagated by its own kω̂, and the next crest the maximum of the sample's
believed shape over one period. Row k uses only samples taken at or before t_k (tested).

On a sea deck (``sea.enabled``) nothing is periodic: the controller sees noisy samples of
the deck's heave (σ = ``estimation.measurement_noise``), roll and pitch (σ =
``sea.attitude_noise``) at ``estimation.measurement_rate``, measured since
:data:`PRE_ROLL` s before the task (the ship's motion sensor runs before the vehicle
comes), and believes the nowcast of :func:`orbitland_viz.quiescence.predict_quiet`: its
autoregressive forecast from the last model sample at or before t_k, read at t_k by the
cubic Hermite interpolant of the forecast's heave and heave rate; λ̂̇_z is the forecast's
rate interpolated linearly and λ̂̈_z that line's slope. TO_CREST is NaN there: a sea has
no next crest to wait for.
"""

from __future__ import annotations

import math

import numpy as np

from . import deck_motion, estimation
from .plate_estimator import EstimatorParams, filter_harmonic_series, filter_series
from .quiescence import QuietLimits, decimation, predict_quiet
from .scenario import Scenario

HEAVE, RATE, ACCELERATION, TO_CREST, TRUTH, GO, JERK, SNAP = range(8)
COLUMNS = 8
#: seeds the heave sensor's noise next to noise.seed (the x sensor uses 13)
HEAVE_STREAM = 17
#: seeds the sea deck's motion sensor (heave, roll, pitch) next to noise.seed
SEA_STREAM = 19
#: s of the sea deck's measurements before t = 0: the predictor's full 240 s window
PRE_ROLL = 240.0
#: s after the touchdown that the quiet window covers too (the vehicle settles on the deck)
SETTLE = 1.0
#: grid of one period on which the nominal heave's crest is found, then refined
CREST_SAMPLES = 4096


def table(scenario: Scenario) -> np.ndarray:
    """(n_steps + 1, COLUMNS): the believed heave and the truth at every control step;
    (0, COLUMNS) when the deck does not heave."""
    p = scenario.platform
    if not deck_motion.heaving(scenario):
        return np.zeros((0, COLUMNS))
    t = np.arange(scenario.n_steps + 1) / scenario.sim.control_rate
    out = np.empty((t.size, COLUMNS))
    out[:, TRUTH] = deck_motion.true_heave(scenario, t).position
    out[:, GO] = 1.0
    out[:, JERK] = out[:, SNAP] = 0.0
    if deck_motion.sea_on(scenario):
        _sea(scenario, t, out)
    elif scenario.estimation.enabled:
        _estimated(scenario, t, out)
    else:
        _nominal(p, t, out)
    return out


#: the columns of :func:`surface`: the deck centre's true x, y and altitude, and the
#: surface's slopes ∂altitude/∂x, ∂altitude/∂y at that step
CENTRE_X, CENTRE_Y, CENTRE_ALTITUDE, SLOPE_X, SLOPE_Y = range(5)
SURFACE_COLUMNS = 5


def surface(scenario: Scenario) -> np.ndarray:
    """(n_steps + 1, SURFACE_COLUMNS): the true tilted deck's plane at every control step,
    whose altitude at (x, y) is c_alt + s_x (x − c_x) + s_y (y − c_y) with s = −(n_x, n_y)/n_z
    for the upward normal n (the surface ``metrics.touchdown`` judges on); (0, 5) when the
    deck does not tilt. Only the touchdown reads it, never the controller."""
    if not deck_motion.tilting(scenario):
        return np.zeros((0, SURFACE_COLUMNS))
    t = np.arange(scenario.n_steps + 1) / scenario.sim.control_rate
    pos, _ = deck_motion.true_centre(scenario, t)
    att = deck_motion.true_attitude(scenario, t)
    n = deck_motion.normal(att[:, 0], att[:, 1])
    return np.column_stack([pos, -n[:, 0] / n[:, 2], -n[:, 1] / n[:, 2]])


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
    ax = deck_motion.nominal_heave(p, t)
    out[:, HEAVE], out[:, RATE], out[:, ACCELERATION] = ax
    out[:, TO_CREST] = (crest_time(p) - t) % p.period
    # the still deck's sum of sines, differentiated twice more in closed form
    for k, a_k, ph_k in ((1, p.amplitude_z, p.phase_z), *p.harmonics_z):
        kw = k * p.omega
        arg = kw * t + ph_k
        out[:, JERK] -= a_k * kw**3 * np.cos(arg)
        out[:, SNAP] += a_k * kw**4 * np.sin(arg)


def samples(scenario: Scenario) -> tuple[np.ndarray, float]:
    """(samples, h): the heave sensor's λ_z*(t_j) + n_j
    (:func:`orbitland_viz.estimation.sensor_samples`)."""
    return estimation.sensor_samples(
        scenario, lambda t: deck_motion.true_heave(scenario, t).position, HEAVE_STREAM)


def _estimated(scenario: Scenario, t: np.ndarray, out: np.ndarray) -> None:
    p, e = scenario.platform, scenario.estimation
    ys, h = samples(scenario)
    period0 = p.period * (1.0 + e.initial_period_error)
    amp0, ph0 = p.amplitude_z * (1.0 + e.initial_amplitude_error), p.phase_z + e.initial_phase_error
    prm = EstimatorParams.from_noise(e.measurement_noise, period0)
    # the last sample taken at or before each step (causal), as plate_belief does
    j = np.minimum(np.floor(t / h + 1e-9).astype(int), ys.size - 1)
    if p.harmonics_z:
        rows = estimation.first_guess_rows(p.harmonics_z, p.amplitude_z, p.phase_z, scenario)
        est = filter_harmonic_series(ys, h, amp0, period0, ph0, rows, prm)
        _estimated_harmonics(est, rows[:, 0], j, t - j * h, out)
        return
    est = filter_series(ys, h, amp0, period0, ph0, prm)
    amp, omega = est[j, 0], 2 * np.pi / est[j, 1]
    phase = est[j, 2] + omega * (t - j * h)
    out[:, HEAVE] = amp * np.sin(phase)
    out[:, RATE] = amp * omega * np.cos(phase)
    out[:, ACCELERATION] = -omega * omega * out[:, HEAVE]
    out[:, TO_CREST] = ((0.5 * np.pi - phase) % (2 * np.pi)) / omega
    out[:, JERK] = -omega * omega * out[:, RATE]
    out[:, SNAP] = -omega * omega * out[:, ACCELERATION]


def _estimated_harmonics(est: np.ndarray, ks: np.ndarray, j: np.ndarray, dt: np.ndarray,
                         out: np.ndarray) -> None:
    """The believed heave of the fundamental and its harmonics (the filter's outputs
    ``est`` of :func:`~orbitland_viz.plate_estimator.filter_harmonic_series`), each term
    propagated from sample j by its own rate kω̂ over ``dt``, and the time to its next crest:
    the maximum over one period of the believed shape, found on the sample's own estimate."""
    omega = 2 * np.pi / est[j, 1]
    orders = np.concatenate([[1.0], ks])
    amps = est[j][:, [0, *range(3, est.shape[1], 2)]]
    phases = est[j][:, [2, *range(4, est.shape[1], 2)]] + np.outer(omega * dt, orders)
    kw = np.outer(omega, orders)
    out[:, HEAVE] = np.sum(amps * np.sin(phases), axis=1)
    out[:, RATE] = np.sum(amps * kw * np.cos(phases), axis=1)
    out[:, ACCELERATION] = -np.sum(amps * kw * kw * np.sin(phases), axis=1)
    out[:, JERK] = -np.sum(amps * kw**3 * np.cos(phases), axis=1)
    out[:, SNAP] = np.sum(amps * kw**4 * np.sin(phases), axis=1)
    # the crest's fundamental phase ψ_c of each sample's estimate (one per sample, shared by
    # the steps that use it): the shape is H(ψ) = Σ A_k sin(kψ + φ_k − kφ_1)
    uniq, back = np.unique(j, return_inverse=True)
    e = est[uniq]
    a_u = e[:, [0, *range(3, e.shape[1], 2)]]
    off = e[:, [2, *range(4, e.shape[1], 2)]] - np.outer(e[:, 2], orders)
    crest = np.empty(uniq.size)
    n = CREST_SAMPLES // 4
    psi = np.arange(n) * (2 * np.pi / n)
    for lo in range(0, uniq.size, 256):
        sl = slice(lo, lo + 256)
        arg = psi[None, :, None] * orders[None, None, :] + off[sl, None, :]
        z = np.sum(a_u[sl, None, :] * np.sin(arg), axis=2)
        i = np.argmax(z, axis=1)
        rows = np.arange(z.shape[0])
        zm, z0, zp = z[rows, i - 1], z[rows, i], z[rows, (i + 1) % n]
        den = zm - 2 * z0 + zp
        shift = np.where(den != 0.0, 0.5 * (zm - zp) / np.where(den != 0.0, den, 1.0), 0.0)
        crest[sl] = (i + shift) * (2 * np.pi / n)
    out[:, TO_CREST] = ((crest[back] - phases[:, 0]) % (2 * np.pi)) / omega


def go_horizon(scenario: Scenario) -> float:
    """The quiet window's horizon, s: the final descent from the hold clearance
    (``control.lock_hold_height`` at the plan's rate) and :data:`SETTLE` after it."""
    task = scenario.task
    rate = abs(task.landing_altitude - task.start_altitude) / (task.ramp_end - task.ramp_start)
    return scenario.control.lock_hold_height / rate + SETTLE


def sea_samples(scenario: Scenario) -> tuple[np.ndarray, float, float]:
    """(samples (n, 3), h, t0): the sea deck's measured heave (m), roll and pitch (rad),
    the true deck plus Gaussian noise, sample i at t0 + i·h from t0 = −PRE_ROLL to the end of
    the task."""
    e = scenario.estimation
    h = 1.0 / e.measurement_rate
    first = -math.floor(PRE_ROLL / h + 1e-9)
    n = math.floor(scenario.task.duration / h + 1e-9) + 1 - first
    t = (first + np.arange(n)) * h
    att = deck_motion.true_attitude(scenario, t)
    truth = np.column_stack([deck_motion.true_heave(scenario, t).position, att])
    rng = np.random.default_rng([scenario.noise.seed, SEA_STREAM])
    sigma = np.array([e.measurement_noise, *[math.radians(scenario.sea.attitude_noise)] * 2])
    return truth + sigma * rng.standard_normal((n, 3)), h, first * h


def sea_prediction(scenario: Scenario, t: np.ndarray, extra: float = 0.0):
    """The quiet-window prediction (:func:`orbitland_viz.quiescence.predict_quiet`) at the
    times ``t`` from :func:`sea_samples`, over :func:`go_horizon` + ``extra`` s with the
    limits ``control.deck_quiet_rate`` and ``control.deck_quiet_tilt``."""
    ys, h, t0 = sea_samples(scenario)
    c = scenario.control
    limits = QuietLimits(c.deck_quiet_rate, math.radians(c.deck_quiet_tilt))
    return predict_quiet(ys, h, t, go_horizon(scenario) + extra, limits, start_time=t0)


def _sea(scenario: Scenario, t: np.ndarray, out: np.ndarray) -> None:
    # Every step between two model samples shares its anchor's forecast, so the predictor
    # runs at the anchors only (4 Hz instead of the control rate). Its window starts at the
    # anchor and reaches a model step further: it covers [t_k, t_k + horizon] of every
    # step k it serves.
    h = 1.0 / scenario.estimation.measurement_rate
    step = decimation(h) * h
    t0 = -math.floor(PRE_ROLL / h + 1e-9) * h
    ends = np.floor((t - t0) / step + 1e-9).astype(np.int64)
    anchors, back = np.unique(ends, return_inverse=True)
    pred = sea_prediction(scenario, t0 + step * anchors.astype(float), extra=step)
    anchor = pred.anchor[back]
    # the cubic Hermite interpolant between the anchor's point and the next, at t_k
    s = (t - anchor) / step
    h0, h1 = pred.heave[back, 0], pred.heave[back, 1]
    r0, r1 = pred.heave_rate[back, 0], pred.heave_rate[back, 1]
    m0, m1 = step * r0, step * r1
    s2, s3 = s * s, s * s * s
    out[:, HEAVE] = ((2 * s3 - 3 * s2 + 1) * h0 + (s3 - 2 * s2 + s) * m0
                     + (-2 * s3 + 3 * s2) * h1 + (s3 - s2) * m1)
    # the rate and the acceleration from the forecast's five-point rates, linear between
    # them: the Hermite's own curvature would weigh the noisy anchor sample 6/Δ² times
    out[:, RATE] = r0 + s * (r1 - r0)
    out[:, ACCELERATION] = (r1 - r0) / step
    out[:, TO_CREST] = np.nan
    out[:, GO] = pred.quiet[back].astype(float)
