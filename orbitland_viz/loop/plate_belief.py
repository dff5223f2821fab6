"""The plate as the controller believes it, at each control step (docs/estimation.md).

Without estimation (``PlateModel.enabled`` false) the belief is the design's plate: the
period, the slope ν and the amplitude it was designed for, and its phase ωt + ϑ_λ.

With estimation the loop never reads the true λ*(t): it takes the noisy samples
``samples[j]`` (taken at j·``sample_period``) once their time has come, runs the filter of
:mod:`orbitland_viz.plate_estimator` on them, and believes its estimates, each clamped to
the design family's range: ω̂ (so T̂ and ν = ω̂²/g), Â, and the phase
φ̂(t) = φ̂_k + ω̂(t − t_k). It writes (Â, T̂, φ̂ wrapped) into ``estimate_out`` at each step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import plate_estimator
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
    #: the design family's range: the estimates are clamped to it
    period_min: float
    period_max: float
    amplitude_min: float
    amplitude_max: float


class Belief(NamedTuple):
    """The plate the controller flies at one step."""

    omega: float
    period: float
    nu: float
    amplitude: float
    #: the plate's phase now: ωt + ϑ_λ, or φ̂(t)
    phase: float


class Sampling(NamedTuple):
    """The estimator's progress through the samples."""

    #: the next sample to take
    next: int
    #: when the last one was taken, s
    last_time: float


@stage
def start(plate, est):
    """The filter's first guess in ``est``; the sampling before the first sample."""
    if plate.enabled:
        plate_estimator.init(est, plate.amplitude0, plate.omega0, plate.phase0)
    return Sampling(0, 0.0)


@stage
def believe(design, plate, est, sampling, samples, estimate_out, omega0, t, dt, k, g):
    """(Belief, Sampling) at step k (t = k·dt); ``omega0`` = 2π/``design.period``.
    ``plate`` is a :class:`PlateEstimator`, ``samples`` and ``estimate_out`` its
    :class:`PlateModel`'s."""
    if not plate.enabled:
        return Belief(omega0, design.period, design.nu, design.amplitude,
                      omega0 * t + design.phase), sampling
    two_pi = 2.0 * math.pi
    j_next, t_sample = sampling.next, sampling.last_time
    # every sample whose time has come (causal: none from the future)
    while j_next < samples.shape[0] and j_next * plate.sample_period <= t + 1e-9 * dt:
        plate_estimator.step(est, samples[j_next],
                             plate.sample_period if j_next > 0 else 0.0, plate.r,
                             plate.q_ab, plate.q_w)
        t_sample = j_next * plate.sample_period
        j_next += 1
    a_hat, w_hat, ph_hat = plate_estimator.outputs(est)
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
    return Belief(omega, period, omega * omega / g, amp, phase), Sampling(j_next, t_sample)
