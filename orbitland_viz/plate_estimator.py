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
#: A harmonic's prior amplitude is at least this fraction of the fundamental's
HARMONIC_PRIOR_FLOOR = 0.1
#: The flown shape's offset from the designed one stays within this many times the
#: designed ratio |c_k| (shape_offsets): initial_harmonics_error in [−0.5, 0.5] puts the
#: true ratio within [2/3, 2] of the guessed, an offset of at most |c_k|, and the filter's
#: noise needs a margin beyond it. The first order is taken about c_k, so it is not
#: trusted much farther ...
SHAPE_TRUST = 1.25
#: ... except by this floor, for a small harmonic: the filter's noise on a ratio (σ ≈ 0.005
#: at σ = 1 cm on A_λ = 0.5 m) stays well inside it
SHAPE_TRUST_FLOOR = 0.02
#: ... and follows the filter's through a low-pass of this many periods: the shape of a
#: plate does not change (the drift scales it whole), while the filter's harmonics wander
#: with its noise (σ ~5 % of ρ_k at σ = 1 cm); flown unsmoothed, each wobble of the shape
#: moved the energy error I' and the lock dropped 1-4 times before touchdown
SHAPE_SMOOTHING = 2.0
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
def _write_fundamental(est, prev, turns, row):
    """row[:3] = (Â, T̂, φ̂ unwrapped) of ``est``; φ̂ is unwrapped against the previous
    sample's wrapped phase ``prev`` with ``turns`` whole turns so far: the new (prev, turns)."""
    a_hat, w_hat, ph = outputs(est)
    if ph - prev > math.pi:
        turns -= 2.0 * math.pi
    elif ph - prev < -math.pi:
        turns += 2.0 * math.pi
    row[0] = a_hat
    row[1] = 2.0 * math.pi / w_hat
    row[2] = ph + turns
    return ph, turns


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
        prev, turns = _write_fundamental(est, prev, turns, out[k])


# --- the fundamental and its harmonics (issue 28) ------------------------------------------
#
# With harmonics the plate is λ* = A sin φ + Σ_k A_k sin(kφ + ϑ_k'), k known whole numbers,
# ω = φ̇ shared. Each harmonic is one more oscillator (a_k, b_k) = A_k (sin, cos) of its
# own phase, turned by kωh between samples:
#
#     a_k⁺ = a_k cos kωh + b_k sin kωh,   b_k⁺ = −a_k sin kωh + b_k cos kωh,
#
# so the Jacobian gains the ω column ∂(a_k⁺, b_k⁺)/∂ω = kh (b_k⁺, −a_k⁺). The sample is
# y = a + Σ a_k + n. The state is x = [a, b, ω, a_2, b_2, …] (the fundamental's three
# first, so :func:`outputs` reads it as it reads the sine's), of size n = 3 + 2m; the
# filter's array holds x, P (n × n) and two n × n scratch matrices (the compiled loop
# allocates nothing).


def harmonic_size(n_harmonics: int) -> int:
    """The length of the filter's array with ``n_harmonics`` harmonics: x, P, F, FP."""
    n = 3 + 2 * n_harmonics
    return n + 3 * n * n


@nb.njit(cache=True, nogil=True)
def init_harmonic(est, amplitude, omega, phase, rows):
    """The first guess with the harmonics ``rows`` (m, 3) = (k, A_k, ϑ_k): each harmonic
    starts at A_k (sin ϑ_k, cos ϑ_k) with the prior σ = PRIOR_AMPLITUDE_REL·A_k, floored at
    PRIOR_AMPLITUDE_REL·HARMONIC_PRIOR_FLOOR·``amplitude`` (a harmonic guessed at zero can
    still grow). A prior as wide as the fundamental's let the k = 2 oscillator take the
    fundamental over, the filter then running at ω/2 (measured: 1 seed of 6 from a 15 %
    period error)."""
    m = rows.shape[0]
    n = 3 + 2 * m
    for j in range(n + n * n):
        est[j] = 0.0
    est[0] = amplitude * math.sin(phase)
    est[1] = amplitude * math.cos(phase)
    est[2] = omega
    var_ab = (PRIOR_AMPLITUDE_REL * amplitude) ** 2
    est[n] = var_ab
    est[n + n + 1] = var_ab
    for i in range(m):
        est[3 + 2 * i] = rows[i, 1] * math.sin(rows[i, 2])
        est[4 + 2 * i] = rows[i, 1] * math.cos(rows[i, 2])
        var_k = (PRIOR_AMPLITUDE_REL * max(abs(rows[i, 1]),
                                           HARMONIC_PRIOR_FLOOR * amplitude)) ** 2
        for j in (3 + 2 * i, 4 + 2 * i):
            est[n + j * n + j] = var_k
    est[n + 2 * n + 2] = (PRIOR_OMEGA_REL * omega) ** 2


@nb.njit(cache=True, nogil=True)
def step_harmonic(est, rows, y, h, r, q_ab, q_w):
    """Predict over h seconds, then take the sample y (m), with the harmonics of orders
    ``rows[:, 0]`` (the rows' other columns are not read). Updates ``est`` (of
    :func:`harmonic_size`) in place."""
    m = rows.shape[0]
    n = 3 + 2 * m
    po, fo, mo = n, n + n * n, n + 2 * n * n
    w = est[2]
    for j in range(n * n):
        est[fo + j] = 0.0
    est[fo + 2 * n + 2] = 1.0
    # x⁻ = f(x) and F = ∂f/∂x, pair by pair (the fundamental is the pair of order 1)
    for i in range(m + 1):
        ia = 0 if i == 0 else 1 + 2 * i
        kk = 1.0 if i == 0 else rows[i - 1, 0]
        c, s = math.cos(kk * w * h), math.sin(kk * w * h)
        a, b = est[ia], est[ia + 1]
        a1 = a * c + b * s
        b1 = -a * s + b * c
        est[ia], est[ia + 1] = a1, b1
        est[fo + ia * n + ia], est[fo + ia * n + ia + 1] = c, s
        est[fo + (ia + 1) * n + ia], est[fo + (ia + 1) * n + ia + 1] = -s, c
        est[fo + ia * n + 2] = kk * h * b1
        est[fo + (ia + 1) * n + 2] = -kk * h * a1
    # FP, then P⁻ = (FP)Fᵀ + Q h, symmetrized
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for q in range(n):
                acc += est[fo + i * n + q] * est[po + q * n + j]
            est[mo + i * n + j] = acc
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for q in range(n):
                acc += est[mo + i * n + q] * est[fo + j * n + q]
            est[po + i * n + j] = acc
            est[po + j * n + i] = acc
    for j in range(n):
        est[po + j * n + j] += (q_w if j == 2 else q_ab) * h
    # update with H = [1, 0, 0, 1, 0, 1, 0, …]: PHᵀ into the scratch row, then K
    e = y - est[0]
    for i in range(m):
        e -= est[3 + 2 * i]
    for i in range(n):
        acc = est[po + i * n]
        for q in range(m):
            acc += est[po + i * n + 3 + 2 * q]
        est[mo + i] = acc
    sv = est[mo] + r
    for q in range(m):
        sv += est[mo + 3 + 2 * q]
    for i in range(n):
        est[i] += est[mo + i] / sv * e
    for i in range(n):
        for j in range(n):
            est[po + i * n + j] -= est[mo + i] * est[mo + j] / sv


@nb.njit(cache=True, nogil=True)
def harmonic_outputs(est, i):
    """(Â_k, its phase now) of the harmonic in pair i (0-based, after the fundamental)."""
    a, b = est[3 + 2 * i], est[4 + 2 * i]
    return math.hypot(a, b), math.atan2(a, b)


@nb.njit(cache=True, nogil=True)
def shape_offsets(est, shape, gain, out):
    """out[2i], out[2i + 1]: the estimated shape's offset δc from the designed one, for
    each harmonic row i of ``shape`` (m, 5): k in column 0, the designed c_k = ρ_k cos χ_k,
    ρ_k sin χ_k in columns 3, 4 (estimation.shape_rows), low-passed: out += gain·(δc −
    out) at each call (once per control step, from out = 0, the guess).

    With z_1 = b + i a = Â e^{iφ̂} and z_k = b_k + i a_k the estimate's ratio is
    ĉ_k = z_k e^{−ikφ̂}/Â (ρ̂_k = Â_k/Â, χ̂_k = φ̂_k − kφ̂: a plate shifted in time keeps
    it), and δc = ĉ_k − c_k, shortened to at most max(SHAPE_TRUST·|c_k|,
    SHAPE_TRUST_FLOOR), the first order's trust region (a filter still settling can swing
    its harmonics far)."""
    a_hat = math.hypot(est[0], est[1])
    ph = math.atan2(est[0], est[1])
    for i in range(shape.shape[0]):
        dx = dy = 0.0
        if a_hat > 0.0:
            arg = shape[i, 0] * ph
            ca, sa = math.cos(arg), math.sin(arg)
            a_k, b_k = est[3 + 2 * i], est[4 + 2 * i]
            dx = (b_k * ca + a_k * sa) / a_hat - shape[i, 3]
            dy = (a_k * ca - b_k * sa) / a_hat - shape[i, 4]
            lim = max(SHAPE_TRUST * math.hypot(shape[i, 3], shape[i, 4]), SHAPE_TRUST_FLOOR)
            r = math.hypot(dx, dy)
            if r > lim:
                dx *= lim / r
                dy *= lim / r
        out[2 * i] += gain * (dx - out[2 * i])
        out[2 * i + 1] += gain * (dy - out[2 * i + 1])


@nb.njit(cache=True, nogil=True)
def run_harmonic(samples, h, amplitude, omega, phase, rows, r, q_ab, q_w, out):
    """:func:`run` with harmonics: out[k] = (Â, T̂, φ̂ unwrapped, then Â_j, φ̂_j wrapped for
    each row j) after sample k."""
    m = rows.shape[0]
    n = 3 + 2 * m
    est = np.empty(n + 3 * n * n)       # harmonic_size(m)
    init_harmonic(est, amplitude, omega, phase, rows)
    prev = phase
    turns = 0.0
    for k in range(samples.shape[0]):
        step_harmonic(est, rows, samples[k], h if k > 0 else 0.0, r, q_ab, q_w)
        prev, turns = _write_fundamental(est, prev, turns, out[k])
        for i in range(m):
            out[k, 3 + 2 * i], out[k, 4 + 2 * i] = harmonic_outputs(est, i)


def filter_harmonic_series(samples: np.ndarray, h: float, amplitude: float, period: float,
                           phase: float, rows, params: EstimatorParams) -> np.ndarray:
    """(N, 3 + 2m) estimates after each sample of a series h apart: (Â, T̂, φ̂ unwrapped),
    then (Â_k, φ̂_k wrapped) for each harmonic row (k, A_k, ϑ_k) of the first guess ``rows``;
    φ̂_k is the harmonic's own phase now, kφ + ϑ_k' for λ* = … + A_k sin(kφ + ϑ_k')."""
    samples = np.ascontiguousarray(samples, dtype=float)
    rows = np.array(rows, dtype=float).reshape(-1, 3)
    out = np.empty((samples.shape[0], 3 + 2 * rows.shape[0]))
    run_harmonic(samples, h, amplitude, 2 * math.pi / period, phase, rows, params.r,
                 params.q_ab, params.q_w, out)
    return out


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
