"""The plate as the controller believes it, at each control step (docs/estimation.md).

Without estimation (``PlateModel.enabled`` false) the belief is the design's plate: the
period, the slope ν and the amplitude it was designed for, and its phase ωt + ϑ_λ.

With estimation the loop never reads the true λ*(t): it takes the noisy samples
``samples[j]`` (taken at j·``sample_period``) once their time has come, runs the filter of
:mod:`orbitland_viz.plate_estimator` on them, and believes its estimates, each clamped to
the design family's range: ω̂ (so T̂ and ν = ω̂²/g), Â, and the phase
φ̂(t) = φ̂_k + ω̂(t − t_k). It writes (Â, T̂, φ̂ wrapped) into ``estimate_out`` at each step.

With harmonics along x (``PlateEstimator.harmonics`` > 0) the filter estimates the
fundamental and every harmonic (:func:`orbitland_viz.plate_estimator.step_harmonic`), and
the constraint the vehicle flies is the estimated plate's: the designed (guessed) shape
offset by the estimated shape's difference to first order, then scaled exactly to the
fundamental's (Â, T̂) (:func:`flown_shape`; docs/deck.md, docs/estimation.md).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import plate_estimator
from . import constraint_shape as cs
from .jit import stage


class DesignPlate(NamedTuple):
    """The plate the design was made for, and the orbit's start (λ*(0), λ̇*(0)) that the
    paper's I (38) is measured against."""

    period: float
    #: ϑ_λ of the design's orbit: the phase the gain tables start from
    phase: float
    nu: float
    amplitude: float
    lam0: float
    lamd0: float


#: the rows of a sine: no harmonics (shared; writable, as every array the loop is
#: specialized for), and no shape for the gains to follow
NO_ROWS = np.zeros((0, 5))
NO_SHAPE_GAINS = np.zeros((0, 1, 1))


class PlateModel(NamedTuple):
    """What the controller knows of the plate (issue 13), one typed record. Built in one
    place, :func:`orbitland_viz.loop.build.plate_model`.

    ``enabled`` false: none of the estimation code runs. ``enabled`` true: the samples, the
    filter's tuning and first guess, and the design family whose gains
    :mod:`~orbitland_viz.loop.modified_lqr` interpolates at (T̂, Â).
    """

    enabled: bool
    #: the measured plate positions, m, one per sample_period from t = 0
    samples: np.ndarray
    sample_period: float
    #: the filter's tuning (EstimatorParams) and first guess (A, ω, ϑ)
    r: float
    q_ab: float
    q_w: float
    amplitude0: float
    omega0: float
    phase0: float
    #: the design family: the grid of T and of A, and gain tables (nT, nA, n, cols) of
    #: simulate.gain_table, all with the orbit phase of the design (the table's origin)
    periods: np.ndarray
    amplitudes: np.ndarray
    tables: np.ndarray
    #: (N, 3) output: Â, T̂, φ̂(t) wrapped, at each control step
    estimate_out: np.ndarray
    #: harmonics along x, (m, 5): the first guess (k, A_k, ϑ_k) and the design's shape
    #: (ρ_k cos χ_k, ρ_k sin χ_k) (estimation.shape_rows); (0, 5) for a sine
    rows: np.ndarray = NO_ROWS
    #: (2m, n, cols) the gain table's derivative along each shape coordinate
    #: (estimation.shape_gain_tables); (0, 1, 1) for a sine
    shape_gains: np.ndarray = NO_SHAPE_GAINS


class PlateEstimator(NamedTuple):
    """The numbers of a :class:`PlateModel` as the loop reads them; its arrays travel
    beside it in :class:`~orbitland_viz.loop.records.LoopRecords` (a record holds no array:
    docs/architecture.md says why). Built by :func:`orbitland_viz.loop.build.estimator`."""

    enabled: bool
    sample_period: float
    r: float
    q_ab: float
    q_w: float
    amplitude0: float
    omega0: float
    phase0: float
    #: the number of harmonics along x the filter estimates (0: the sine's filter)
    harmonics: int
    #: ϑ_λ + ω t_min: the fundamental's phase at the design plate's minimum (harmonics)
    phase_min: float
    #: the design family's range: the estimates are clamped to it
    period_min: float
    period_max: float
    amplitude_min: float
    amplitude_max: float
    #: the flown shape's low-pass, per control step: dt/(SHAPE_SMOOTHING·T)
    #: (plate_estimator.shape_offsets; 0 without harmonics along x)
    shape_gain: float = 0.0


class Belief(NamedTuple):
    """The plate the controller flies at one step."""

    omega: float
    period: float
    nu: float
    amplitude: float
    #: the plate's phase now: ωt + ϑ_λ, or φ̂(t)
    phase: float
    #: flown on the estimate; then, with harmonics, the constraint's scales in amplitude
    #: α = Â/A_λ and in rate β = (T/T̂)², and the plate's angle from its minimum φ̂ − (ϑ_λ +
    #: ω t_min) (1, 1, 0 otherwise: nothing reads them)
    estimated: bool = False
    alpha: float = 1.0
    beta: float = 1.0
    orbit_arg: float = 0.0


class Sampling(NamedTuple):
    """The estimator's progress through the samples."""

    #: the next sample to take
    next: int
    #: when the last one was taken, s
    last_time: float


@stage
def start(plate, est, rows):
    """The filter's first guess in ``est``; the sampling before the first sample."""
    if plate.enabled and plate.harmonics > 0:
        plate_estimator.init_harmonic(est, plate.amplitude0, plate.omega0, plate.phase0, rows)
    elif plate.enabled:
        plate_estimator.init(est, plate.amplitude0, plate.omega0, plate.phase0)
    return Sampling(0, 0.0)


@stage
def believe(design, plate, est, sampling, samples, rows, estimate_out, offsets, omega0, t, dt,
            k, g):
    """(Belief, Sampling) at step k (t = k·dt); ``omega0`` = 2π/``design.period``.
    ``plate`` is a :class:`PlateEstimator`, ``samples``, ``rows`` and ``estimate_out`` its
    :class:`PlateModel`'s; ``offsets`` receives the estimated shape's offsets (harmonics)."""
    if not plate.enabled:
        return Belief(omega0, design.period, design.nu, design.amplitude,
                      omega0 * t + design.phase, False, 1.0, 1.0, 0.0), sampling
    return estimate(design, plate, est, sampling, samples, rows, estimate_out, offsets, t, dt,
                    k, g)


@stage
def estimate(design, plate, est, sampling, samples, rows, estimate_out, offsets, t, dt, k, g):
    """:func:`believe` on the estimated plate: take the samples due by t into the filter
    and believe its estimates, clamped to the design family's range; with harmonics, the
    shape's offsets δc (:func:`~orbitland_viz.plate_estimator.shape_offsets`)."""
    two_pi = 2.0 * math.pi
    j_next, t_sample = sampling.next, sampling.last_time
    # every sample whose time has come (causal: none from the future)
    while j_next < samples.shape[0] and j_next * plate.sample_period <= t + 1e-9 * dt:
        h = plate.sample_period if j_next > 0 else 0.0
        if plate.harmonics > 0:
            plate_estimator.step_harmonic(est, rows, samples[j_next], h, plate.r, plate.q_ab,
                                          plate.q_w)
        else:
            plate_estimator.step(est, samples[j_next], h, plate.r, plate.q_ab, plate.q_w)
        t_sample = j_next * plate.sample_period
        j_next += 1
    a_hat, w_hat, ph_hat = plate_estimator.outputs(est)
    if plate.harmonics > 0:
        plate_estimator.shape_offsets(est, rows, plate.shape_gain, offsets)
    # the family covers the range the estimate may take; outside it, its edge
    w_lo = two_pi / plate.period_max
    w_hi = two_pi / plate.period_min
    omega = min(max(w_hat, w_lo), w_hi)
    period = two_pi / omega
    amp = min(max(a_hat, plate.amplitude_min), plate.amplitude_max)
    phase = ph_hat + omega * (t - t_sample)
    estimate_out[k, 0] = amp
    estimate_out[k, 1] = period
    estimate_out[k, 2] = (phase + math.pi) % two_pi - math.pi
    ratio = design.period / period
    return (Belief(omega, period, omega * omega / g, amp, phase, True, amp / design.amplitude,
                   ratio * ratio, phase - plate.phase_min), Sampling(j_next, t_sample))


@stage
def flown_shape(shape, series, belief, offsets):
    """(the constraint the vehicle flies at this step, the belief it flies it on): with
    harmonics on the estimated plate the designed shape offset by the estimated one's
    ``offsets`` (:func:`~orbitland_viz.loop.constraint_shape.flown`, when the series
    carries its sensitivities) and scaled to the estimate (α, β of :class:`Belief`); the
    plate's angle from its minimum then counts from the flown shape's minimum. Else
    ``shape`` and ``belief``."""
    if belief.estimated and shape.general:
        if shape.terms == 0:
            return cs.scaled(shape, belief.alpha, belief.beta), belief
        flown = cs.flown(shape, series, offsets, belief.alpha, belief.beta)
        # φ̂ − (ϑ_λ + ω t_min): ω = 1/tau_rate, the design's (t_min is in its time)
        arg = belief.orbit_arg - (flown.t_min - shape.t_min) / shape.tau_rate
        return flown, Belief(belief.omega, belief.period, belief.nu, belief.amplitude,
                             belief.phase, True, belief.alpha, belief.beta, arg)
    return shape, belief
