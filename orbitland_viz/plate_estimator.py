"""Online estimate of the plate's amplitude, period and phase from noisy position samples.

The method (docs/estimation.md has the measurements behind the choice) is an extended
Kalman filter on the harmonic oscillator p̈ = −ω² p of unknown ω, the plate's model of
(33)-(34) between drifts (DESIGN note "Drift and estimation"). Its state is

    x = [a, b, ω],   a = A sin φ,  b = A cos φ,   so that λ* = a,

and between two samples h apart the oscillator turns (a, b) by the angle ωh exactly:

    a⁺ = a cos ωh + b sin ωh,   b⁺ = −a sin ωh + b cos ωh,   ω⁺ = ω.

The Jacobian of that map is [[c, s, h b⁺], [−s, c, −h a⁺], [0, 0, 1]]. The drifts enter as
random walks: q_ab per second on a and b (the amplitude), q_ω per second on ω (the period).
The measurement is y = a + n, n ~ N(0, σ²). The estimates are Â = √(a² + b²),
T̂ = 2π/ω, and the plate's phase now, φ̂ = atan2(a, b); between samples the controller
propagates φ̂ + ω̂(t − t_k).

The functions below are numba-compiled and take the filter as one float array
(:data:`STATE_SIZE` entries: x, then P row by row), so the compiled closed loop
(:mod:`orbitland_viz.loop.plate_belief`) runs the very same code, one step per sample, causally: a
sample taken at t_k is used from t_k on. :class:`PlateEstimator` wraps them for plain
Python (tests, benchmarks).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

#: x (3) then P (3 × 3, row-major)
STATE_SIZE = 12
#: The prior standard deviations of the first guess, relative: the acceptance range of
#: issue 13 is ±15 % of T (20 % must converge within 3 periods), and 50 % of A.
PRIOR_OMEGA_REL = 0.25
PRIOR_AMPLITUDE_REL = 0.5
#: Process noise: the drift rates the filter is tuned for (issue 13: |Ṫ| ≤ 0.01 s/s,
#: |Ȧ| ≤ 0.004 m/s), as random-walk intensities, see EstimatorParams.from_rates.
DESIGN_PERIOD_RATE = 0.01
DESIGN_AMPLITUDE_RATE = 0.004


class EstimatorParams(NamedTuple):
    """The filter's tuning, one typed record (numba reads a NamedTuple by field)."""

    #: σ² of a position sample, m² (floored so that noise-free samples stay well posed)
    r: float
    #: random-walk intensity on a and b, m²/s
    q_ab: float
    #: random-walk intensity on ω, rad²/s³
    q_w: float

    @classmethod
    def from_noise(cls, sigma: float, period: float, *, period_rate: float = DESIGN_PERIOD_RATE,
                   amplitude_rate: float = DESIGN_AMPLITUDE_RATE,
                   time_constant: float | None = None) -> EstimatorParams:
        """Tuning from the sensor's σ and the drift it must follow.

        A random walk of intensity q moves by √(q τ) over a time τ; a steady drift moves
        by rate·τ. Setting the two equal over the tracking horizon τ (one period by
        default) gives q = rate²·τ: the filter then keeps up with the design drift with a
        lag of about one horizon's worth of drift, and no more jitter than it needs.
        """
        tau = period if time_constant is None else time_constant
        omega = 2 * math.pi / period
        w_rate = omega * period_rate / period          # |ω̇| = 2π|Ṫ|/T²
        return cls(max(sigma * sigma, 1e-10), max(amplitude_rate**2 * tau, 1e-12),
                   max(w_rate**2 * tau, 1e-12))


@nb.njit(cache=True, nogil=True)
def init(est, amplitude, omega, phase):
    """The first guess x = [A sin ϑ, A cos ϑ, ω] with the prior of PRIOR_*_REL."""
    for j in range(STATE_SIZE):
        est[j] = 0.0
    est[0] = amplitude * math.sin(phase)
    est[1] = amplitude * math.cos(phase)
    est[2] = omega
    var_ab = (PRIOR_AMPLITUDE_REL * amplitude) ** 2
    est[3] = var_ab
    est[7] = var_ab
    est[11] = (PRIOR_OMEGA_REL * omega) ** 2


@nb.njit(cache=True, nogil=True)
def step(est, y, h, r, q_ab, q_w):
    """Predict over h seconds, then take the sample y (m). Updates ``est`` in place."""
    a, b, w = est[0], est[1], est[2]
    c, s = math.cos(w * h), math.sin(w * h)
    a1 = a * c + b * s
    b1 = -a * s + b * c
    # F = [[c, s, h b1], [−s, c, −h a1], [0, 0, 1]]
    f00, f01, f02 = c, s, h * b1
    f10, f11, f12 = -s, c, -h * a1
    p00, p01, p02 = est[3], est[4], est[5]
    p10, p11, p12 = est[6], est[7], est[8]
    p20, p21, p22 = est[9], est[10], est[11]
    # M = F P
    m00 = f00 * p00 + f01 * p10 + f02 * p20
    m01 = f00 * p01 + f01 * p11 + f02 * p21
    m02 = f00 * p02 + f01 * p12 + f02 * p22
    m10 = f10 * p00 + f11 * p10 + f12 * p20
    m11 = f10 * p01 + f11 * p11 + f12 * p21
    m12 = f10 * p02 + f11 * p12 + f12 * p22
    m20, m21, m22 = p20, p21, p22
    # P⁻ = M Fᵀ + Q
    n00 = m00 * f00 + m01 * f01 + m02 * f02 + q_ab * h
    n01 = m00 * f10 + m01 * f11 + m02 * f12
    n02 = m02
    n11 = m10 * f10 + m11 * f11 + m12 * f12 + q_ab * h
    n12 = m12
    n22 = m22 + q_w * h
    n20 = m20 * f00 + m21 * f01 + m22 * f02
    n21 = m20 * f10 + m21 * f11 + m22 * f12
    # symmetrize from the lower triangle's twins (round-off)
    n02 = 0.5 * (n02 + n20)
    n12 = 0.5 * (n12 + n21)
    # update with H = [1, 0, 0]
    sv = n00 + r
    k0, k1, k2 = n00 / sv, n01 / sv, n02 / sv
    e = y - a1
    est[0] = a1 + k0 * e
    est[1] = b1 + k1 * e
    est[2] = w + k2 * e
    est[3] = n00 - k0 * n00
    est[4] = n01 - k0 * n01
    est[5] = n02 - k0 * n02
    est[6] = est[4]
    est[7] = n11 - k1 * n01
    est[8] = n12 - k1 * n02
    est[9] = est[5]
    est[10] = est[8]
    est[11] = n22 - k2 * n02


@nb.njit(cache=True, nogil=True)
def outputs(est):
    """(Â, ω̂, φ̂): the amplitude, the angular rate and the phase of the plate now."""
    return math.hypot(est[0], est[1]), est[2], math.atan2(est[0], est[1])


@nb.njit(cache=True, nogil=True)
def run(samples, h, amplitude, omega, phase, r, q_ab, q_w, out):
    """Filter a whole series of samples h apart (the first at t = 0): out[k] = (Â, T̂, φ̂)
    after sample k, φ̂ unwrapped."""
    est = np.empty(STATE_SIZE)
    init(est, amplitude, omega, phase)
    prev = phase
    turns = 0.0
    for k in range(samples.shape[0]):
        step(est, samples[k], h if k > 0 else 0.0, r, q_ab, q_w)
        a_hat, w_hat, ph = outputs(est)
        if ph - prev > math.pi:
            turns -= 2.0 * math.pi
        elif ph - prev < -math.pi:
            turns += 2.0 * math.pi
        prev = ph
        out[k, 0] = a_hat
        out[k, 1] = 2.0 * math.pi / w_hat
        out[k, 2] = ph + turns


class PlateEstimator:
    """The filter for plain Python: :meth:`update` per sample, :attr:`estimate` after it."""

    def __init__(self, amplitude: float, period: float, phase: float,
                 params: EstimatorParams) -> None:
        self.params = params
        self.state = np.empty(STATE_SIZE)
        init(self.state, amplitude, 2 * math.pi / period, phase)

    def update(self, y: float, h: float) -> None:
        """Predict over h seconds since the last sample (0 for the first), then take y."""
        p = self.params
        step(self.state, y, h, p.r, p.q_ab, p.q_w)

    @property
    def estimate(self) -> tuple[float, float, float]:
        """(Â, T̂, φ̂) now, m, s, rad in (−π, π]."""
        a, w, ph = outputs(self.state)
        return a, 2 * math.pi / w, ph


def filter_series(samples: np.ndarray, h: float, amplitude: float, period: float,
                  phase: float, params: EstimatorParams) -> np.ndarray:
    """(N, 3) estimates (Â, T̂, φ̂ unwrapped) after each sample of a series h apart."""
    samples = np.ascontiguousarray(samples, dtype=float)
    out = np.empty((samples.shape[0], 3))
    run(samples, h, amplitude, 2 * math.pi / period, phase, params.r, params.q_ab,
        params.q_w, out)
    return out
