"""Inverse design (Section VI): the virtual constraint f_φ(λ) from the plate's motion λ*(t).

With the paper's family (x = λ, z = z*, θ = 0, ψ = π/2) the limit system (3) is
λ̈ = −g tan f_φ(λ) (α = m, β = 0, γ = m g tan f_φ, from (5)). It is conservative, so its
orbits are the curves λ̇² = h(λ) with h′(λ) = 2λ̈ = −2g tan f_φ(λ):

    f_φ(λ) = atan(−h′(λ)/(2g)).

A sine λ* = A sin(ωt + ϑ) gives h = ω²(A² − λ²) and f_φ = atan(νλ), (32c).

The plate's (λ*, λ̇*) curve is of this kind only if its two branches (λ̇* > 0 from the
minimum to the maximum, λ̇* < 0 back) carry the same λ̇*² at each λ: motions symmetric in
time about their turning points. For any other motion the **closest realizable orbit** is
taken in the least-squares sense on λ̇²: at each λ, h(λ) minimizes
(h − λ̇_up²)² + (h − λ̇_down²)², i.e. h = ½(λ̇_up² + λ̇_down²). The residual
½|λ̇_up² − λ̇_down²| is reported (:class:`Realization`). Averaging can change the period
∮dλ/√h; h is then scaled by (P/T)² so the orbit keeps the plate's period T exactly (the
correction factor is reported too).

Representation: the slope s(λ) = tan f_φ = −h′/(2g) is interpolated by a Chebyshev series
in u = (2λ − λ_max − λ_min)/(λ_max − λ_min) at Chebyshev-Lobatto nodes, from the data
directly (h′/2 is the mean of the two branches' λ̈ at λ), and h = −2g∫s from λ_min is its
integral series (h(λ_min) = 0; h(λ_max) = 0 to round-off). s is evaluated by the
Chebyshev recurrence in casadi (so AD differentiates it exactly), in numpy and in the
compiled loop; beyond the turning points s bends C¹ towards the paper's slope ν
(:data:`CONTINUATION_WIDTH`), so a vehicle that starts outside the orbit sees a smooth,
restoring constraint.

The realized orbit is parametrized by θ with λ = c − r cos θ (c, r the centre and half
range): then λ̇ = r sin θ·θ̇ and θ̇ = √q(θ), q = h/((λ − λ_min)(λ_max − λ)) > 0, smooth and
2π-periodic. The time along it, τ(θ) = ∫dθ/√q, gives the period and θ(t) (a Fourier
series), hence λ, λ̇, λ̈ at any t. θ = 0 (the minimum) is placed at the plate's minimum.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.polynomial import chebyshev as C

from . import plate_motion
from .physics import G

if TYPE_CHECKING:       # the scenario's validation imports this module (turning_points)
    from .constraints import ConstraintFamily

#: Chebyshev-Lobatto nodes for h(λ): h is analytic on [λ_min, λ_max] (the odd powers of
#: √(λ_max − λ) of the two branches cancel in their mean), so 256 nodes reach round-off for
#: harmonics up to k = 8 (the fit error is reported).
N_NODES = 256
#: Past the turning points s(λ) bends from its edge slope to the paper's slope ν:
#: s = s_e + ν·dl + (s′_e − ν)·ε·(1 − e^(−|dl|/ε))·sign(dl), ε this fraction of the half
#: range. C¹ at the edge and restoring further out even where the series' own slope at the
#: edge is negative (a plate that dwells at its turning points); a vehicle that starts off
#: the orbit sees a confining constraint.
CONTINUATION_WIDTH = 0.1
#: At most this fraction of |s_e| may the bend take back past an edge (sign_keeping_width).
SIGN_MARGIN = 0.5


def sign_keeping_width(s_edge: float, ds_edge: float, nu: float) -> float:
    """The largest ε of the continuation for which s keeps the sign it has at the edge.

    Outward from an edge (a = |dl|) the continuation is
    |s| = |s_e| + ν·a − D·ε·(1 − e^(−a/ε)) with D = ν − s′_e (s′_e taken along λ). Where
    the plate dwells at a turning point, s′_e < 0 (D > ν) and the bend first takes |s|
    down: by D − ν − ν·ln(D/ν) times ε at a = ε·ln(D/ν), its minimum. A fixed ε = 0.1·r
    let it cross zero a few mm past the edge: an unstable equilibrium of the limit system
    (3) next to the orbit's turning point and, beyond it, a second well whose I = 0 level
    set is a second, larger orbit (docs/harmonics.md §6, measured). The width returned
    keeps the dip below :data:`SIGN_MARGIN`·|s_e|; inf when the bend never dips (D ≤ ν).
    """
    d = nu - ds_edge
    if d <= nu:
        return math.inf
    dip = d - nu - nu * math.log(d / nu)
    return SIGN_MARGIN * s_edge / dip if dip > 0.0 else math.inf
#: θ samples for the period integral and the time parametrization (spectral accuracy).
N_THETA = 512


@dataclass(frozen=True)
class TiltSeries:
    """tan f_φ(λ) = s(λ) as a Chebyshev series in u on [lo, hi], and h(λ) = λ̇² on the orbit.

    ``nu0`` is the ν the series was designed for: a slope ν' (phase-locked modulation)
    scales s and h by ν'/ν0, exactly as it scales νλ in (32c).
    """

    lo: float
    hi: float
    h_coeffs: tuple[float, ...]
    s_coeffs: tuple[float, ...]
    nu0: float

    @property
    def centre(self) -> float:
        return 0.5 * (self.lo + self.hi)

    @property
    def radius(self) -> float:
        return 0.5 * (self.hi - self.lo)

    @functools.cached_property
    def blend(self) -> float:
        """ε of the continuation past the turning points, m (module docstring): the
        :data:`CONTINUATION_WIDTH` of the half range, or less where that would make s
        change sign past an edge (:func:`sign_keeping_width`)."""
        c0 = np.array(self.s_coeffs)
        c1 = C.chebder(c0) / self.radius
        width = CONTINUATION_WIDTH * self.radius
        for edge in (-1.0, 1.0):
            width = min(width, sign_keeping_width(abs(float(C.chebval(edge, c0))),
                                                  float(C.chebval(edge, c1)), self.nu0))
        return width

    def slope(self, lam) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s(λ), s′(λ), s″(λ) in numpy (restoring continuation outside [lo, hi])."""
        lam = np.asarray(lam, dtype=float)
        r = self.radius
        u = (lam - self.centre) / r
        uc = np.clip(u, -1.0, 1.0)
        c0 = np.array(self.s_coeffs)
        c1 = C.chebder(c0) / r
        c2 = C.chebder(c1) / r
        s_e, d_e, dd_e = C.chebval(uc, c0), C.chebval(uc, c1), C.chebval(uc, c2)
        dl = (u - uc) * r
        eps, nu = self.blend, self.nu0
        ex = np.exp(-np.abs(dl) / eps)
        s = s_e + nu * dl + (d_e - nu) * eps * (1 - ex) * np.sign(dl)
        ds = np.where(dl == 0, d_e, nu + (d_e - nu) * ex)
        dds = np.where(dl == 0, dd_e, -(d_e - nu) / eps * ex * np.sign(dl))
        return s, ds, dds

    def energy(self, lam) -> np.ndarray:
        """h(λ): λ̇² on the realized orbit at λ (continued as −2g∫s past the turning points)."""
        lam = np.asarray(lam, dtype=float)
        r = self.radius
        u = (lam - self.centre) / r
        uc = np.clip(u, -1.0, 1.0)
        h_e = C.chebval(uc, np.array(self.h_coeffs))
        c0 = np.array(self.s_coeffs)
        s_e, d_e = C.chebval(uc, c0), C.chebval(uc, C.chebder(c0) / r)
        dl = (u - uc) * r
        eps, nu = self.blend, self.nu0
        a = np.abs(dl)
        return h_e - 2 * G * (s_e * dl + 0.5 * nu * dl * dl
                              + (d_e - nu) * eps * (a - eps * (1 - np.exp(-a / eps))))

    def casadi_slope(self, lam, scale=1.0):
        """s(λ)·scale as a casadi expression (Chebyshev recurrence; exact AD)."""
        import casadi as ca
        r = self.radius
        u = (lam - self.centre) / r
        c0 = np.array(self.s_coeffs)
        c1 = C.chebder(c0) / r

        def cheb(coeffs, x):
            t_prev, t_cur = 1.0 + 0 * x, x
            out = coeffs[0] * t_prev + (coeffs[1] * t_cur if len(coeffs) > 1 else 0)
            for ck in coeffs[2:]:
                t_prev, t_cur = t_cur, 2 * x * t_cur - t_prev
                out = out + ck * t_cur
            return out

        eps, nu = self.blend, self.nu0

        def beyond(edge, sign):
            s_e, d_e = float(C.chebval(sign, c0)), float(C.chebval(sign, c1))
            dl = lam - edge
            return (s_e + nu * dl
                    + sign * (d_e - nu) * eps * (1 - ca.exp(-sign * dl / eps)))

        s = ca.if_else(u > 1, beyond(self.hi, 1.0),
                       ca.if_else(u < -1, beyond(self.lo, -1.0), cheb(c0, u)))
        return s * scale


@dataclass(frozen=True)
class Realization:
    """The realized constraint and orbit for a plate motion, with how well they match.

    - ``symmetric``: the two branches agree (λ̇² residual below round-off level);
    - ``residual_v2``: max over λ of ½|λ̇_up² − λ̇_down²| (m²/s²), the least-squares
      residual of the criterion; ``residual_v``: max |√h − |λ̇*|| over the motion (m/s);
    - ``residual_x``: max_t |λ_orbit(t) − λ*(t)| (m), the timing mismatch;
    - ``period_raw``: ∮dλ/√h before the period correction, ``period_scale`` = (P/T)²;
    - ``period``: ∮dλ/√h after it (equal to T to round-off);
    - ``fit_error``: max |h_series − h| at the check points off the nodes (m²/s²).
    """

    tilt: TiltSeries
    period: float
    t_min: float
    theta_coeffs: tuple[tuple[float, ...], tuple[float, ...]]   # Fourier of θ(t) − ω(t − t_min)
    symmetric: bool
    residual_v2: float
    residual_v: float
    residual_x: float
    period_raw: float
    period_scale: float
    fit_error: float
    #: q(λ) = h/((λ − λ_min)(λ_max − λ)) as a Chebyshev series in u (θ̇² = q)
    q_coeffs: tuple[float, ...] = ()
    #: τ(θ) = tau_rate·θ + Σ tau_coeffs[k−1] sin kθ, the time from the minimum
    tau_rate: float = 0.0
    tau_coeffs: tuple[float, ...] = ()

    def theta(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """θ(t), θ̇(t), θ̈(t) of the realized orbit."""
        w = 2 * math.pi / self.period
        tau = np.asarray(t, dtype=float) - self.t_min
        a, b = (np.array(c) for c in self.theta_coeffs)
        n = np.arange(1, a.size + 1)
        arg = np.multiply.outer(w * tau, n)
        cs, sn = np.cos(arg), np.sin(arg)
        th = w * tau + cs @ a + sn @ b
        thd = w + (-sn @ (a * n * w) + cs @ (b * n * w))
        thdd = -(cs @ (a * (n * w) ** 2) + sn @ (b * (n * w) ** 2))
        return th, thd, thdd

    def orbit(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """λ(t), λ̇(t), λ̈(t) on the realized orbit (the limit system's solution)."""
        th, thd, thdd = self.theta(t)
        c, r = self.tilt.centre, self.tilt.radius
        lam = c - r * np.cos(th)
        lamd = r * np.sin(th) * thd
        lamdd = r * np.cos(th) * thd**2 + r * np.sin(th) * thdd
        return lam, lamd, lamdd


#: Series coefficients below this fraction of the largest are dropped from the tail: the
#: node values carry ~1e-12 of noise (from inverting λ*(t) on the branches), and
#: the compiled loop evaluates every coefficient at every step.
TRIM = 1e-10


def trim_coefficients(c: np.ndarray) -> np.ndarray:
    keep = np.flatnonzero(np.abs(c) > TRIM * max(float(np.max(np.abs(c))), 1e-300))
    return c[:keep[-1] + 1] if keep.size else c[:1]


def _branch_times(amplitude, period, phase, harmonics, n_samples=plate_motion.CHECK_SAMPLES):
    """Times of the plate's minimum and maximum (refined by Newton on λ̇* = 0)."""
    t = np.arange(n_samples) * (period / n_samples)
    lam, _, _ = plate_motion.motion(t, amplitude, period, phase, harmonics)
    out = []
    for i in (int(np.argmin(lam)), int(np.argmax(lam))):
        ti = t[i]
        for _ in range(30):
            _, v, a = plate_motion.motion(ti, amplitude, period, phase, harmonics)
            step = float(v) / float(a)
            ti -= step
            if abs(step) < 1e-15 * period:
                break
        out.append(float(ti))
    t_min, t_max = out
    if t_max < t_min:
        t_max += period
    return t_min, t_max


def _invert_branch(lam_target, t_a, t_b, args, iters=80):
    """t in [t_a, t_b] with λ*(t) = λ_target on a monotone branch (vectorized bisection)."""
    lo = np.full_like(lam_target, t_a)
    hi = np.full_like(lam_target, t_b)
    lam_a = float(plate_motion.motion(t_a, *args)[0])
    rising = float(plate_motion.motion(t_b, *args)[0]) > lam_a
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        lm = plate_motion.motion(mid, *args)[0]
        below = (lm < lam_target) if rising else (lm > lam_target)
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def _period_integral(tilt: TiltSeries, n: int = N_THETA) -> tuple[float, np.ndarray]:
    """∮dλ/√h = 2∫_0^π dθ/√q(θ), and 1/√q on n uniform θ over [0, 2π) (midpoints)."""
    th = (np.arange(n) + 0.5) * (2 * math.pi / n)
    c, r = tilt.centre, tilt.radius
    lam = c - r * np.cos(th)
    q = tilt.energy(lam) / (r * r * np.sin(th) ** 2)
    if np.any(q <= 0):
        raise ValueError("h(λ) is not positive between the turning points")
    inv = 1.0 / np.sqrt(q)
    return float(np.mean(inv) * 2 * math.pi), inv


def realize(amplitude: float, period: float, phase: float,
            harmonics: Sequence[tuple[int, float, float]] = (), *,
            n_nodes: int = N_NODES, n_fourier: int = 64) -> Realization:
    """The constraint f_φ = atan(−h′/(2g)) and its orbit for the plate's motion.

    The motion must have one maximum and one minimum per period (the scenario checks it).
    """
    args = (amplitude, period, phase, tuple(harmonics))
    t_min, t_max = _branch_times(*args)
    lo = float(plate_motion.motion(t_min, *args)[0])
    hi = float(plate_motion.motion(t_max, *args)[0])
    r, c = 0.5 * (hi - lo), 0.5 * (hi + lo)

    def branches(lam):
        t_up = _invert_branch(lam, t_min, t_max, args)
        t_dn = _invert_branch(lam, t_max, t_min + period, args)
        # the turning points themselves: bisection on λ*(t) = λ_min is ill-conditioned there
        t_up = np.where(lam <= lo, t_min, np.where(lam >= hi, t_max, t_up))
        t_dn = np.where(lam <= lo, t_min + period, np.where(lam >= hi, t_max, t_dn))
        _, v_up, a_up = plate_motion.motion(t_up, *args)
        _, v_dn, a_dn = plate_motion.motion(t_dn, *args)
        return v_up**2, v_dn**2, a_up, a_dn

    # s = −h′/(2g) straight from the data: on each branch d(λ̇²)/dλ = 2λ̈, so the mean of
    # the branches' λ̇² has h′/2 = the mean of their λ̈ (no differentiation of a fit)
    u_nodes = np.cos(np.pi * np.arange(n_nodes + 1) / n_nodes)      # Lobatto, 1 → −1
    vu, vd, au, ad = branches(c + r * u_nodes)
    h_nodes = 0.5 * (vu + vd)
    s_c0 = trim_coefficients(C.chebfit(u_nodes, -0.5 * (au + ad) / G, n_nodes))
    nu0 = (2 * math.pi / period) ** 2 / G

    def series(sc):
        h_c = -2 * G * r * C.chebint(sc, lbnd=-1.0)                 # h(λ_min) = 0
        return TiltSeries(lo, hi, tuple(map(float, h_c)), tuple(map(float, sc)), nu0)

    tilt = series(s_c0)
    # residuals of the criterion and of the fit, off the nodes
    u_chk = np.cos(np.pi * (np.arange(4 * n_nodes) + 0.5) / (4 * n_nodes))
    vu_c, vd_c, _, _ = branches(c + r * u_chk)
    fit_error = float(np.max(np.abs(tilt.energy(c + r * u_chk) - 0.5 * (vu_c + vd_c))))
    residual_v2 = float(np.max(0.5 * np.abs(vu_c - vd_c)))
    p_raw, _ = _period_integral(tilt)
    scale = (p_raw / period) ** 2
    tilt = series(s_c0 * scale)
    p_new, inv_sqrt_q = _period_integral(tilt)
    # the time along the orbit: τ(θ) = ∫_0^θ dθ'/√q, from the Fourier series of 1/√q
    # (even in θ, since q depends on cos θ only: τ is odd and so is θ(t) − ω(t − t_min))
    nt = inv_sqrt_q.size
    k = np.arange(nt // 2)
    spec = (np.fft.rfft(inv_sqrt_q) / nt)[:k.size] * np.exp(-1j * k * math.pi / nt)
    a0, kk, sk = spec[0].real, k[1:], spec[1:]

    def tau_and_slope(th):
        e = np.exp(1j * np.multiply.outer(th, kk))
        tau = a0 * th + 2 * np.real((e - 1) @ (sk / (1j * kk)))
        return tau, a0 + 2 * np.real(e @ sk)

    w = 2 * math.pi / period
    n_t = 4 * n_fourier
    times = np.arange(n_t) * (period / n_t)
    th = w * times
    for _ in range(50):
        f, slope = tau_and_slope(th)
        f = f - times
        th = th - f / slope
        if np.max(np.abs(f)) < 1e-13 * period:
            break
    dev = np.fft.rfft(th - w * times) / n_t
    a = tuple(map(float, 2 * dev[1:n_fourier + 1].real))
    b = tuple(map(float, -2 * dev[1:n_fourier + 1].imag))
    real = Realization(tilt, period, t_min, (a, b), False, residual_v2, 0.0, 0.0, p_raw,
                       scale, fit_error)
    u_g = np.cos(np.pi * (np.arange(n_nodes) + 0.5) / n_nodes)          # Gauss: interior
    q_c = trim_coefficients(C.chebfit(u_g, tilt.energy(c + r * u_g) / (r * r * (1 - u_g**2)),
                          n_nodes - 1))
    tau_c = trim_coefficients(2 * sk.real / kk)
    # residuals against the plate over one period
    tt = t_min + np.arange(2048) * (period / 2048)
    lam_p, lamd_p, _ = plate_motion.motion(tt, *args)
    lam_o, _, _ = real.orbit(tt)
    residual_x = float(np.max(np.abs(lam_o - lam_p)))
    residual_v = float(np.max(np.abs(np.sqrt(np.maximum(tilt.energy(lam_p), 0.0))
                                     - np.abs(lamd_p))))
    symmetric = residual_v2 < 1e-9 * max(1.0, float(np.max(h_nodes)))
    if not abs(p_new - period) < 1e-9 * period:
        raise ValueError(f"the period correction failed: ∮dλ/√h = {p_new} s, T = {period} s")
    return Realization(tilt, period, t_min, (a, b), symmetric, residual_v2, residual_v,
                       residual_x, p_raw, scale, fit_error, tuple(map(float, q_c)), float(a0),
                       tuple(map(float, tau_c)))


def period_at_energy(tilt: TiltSeries, energy: float, n: int = 512) -> float:
    """∮dλ/√(h(λ) + E): the period of the limit system's orbit whose integral I = λ̇² − h
    is ``energy`` (E = 0: the realized orbit), s. Its turning points solve h = −E (by
    bisection, on the continued h past the edges for E > 0); λ = c − r cos θ between them
    makes the integrand smooth, so the midpoint rule converges fast."""
    def root(a: float, b: float) -> float:      # h + E changes sign on [a, b]
        fa = float(tilt.energy(a)) + energy
        for _ in range(52):
            m = 0.5 * (a + b)
            fm = float(tilt.energy(m)) + energy
            a, b, fa = (m, b, fm) if (fm > 0.0) == (fa > 0.0) else (a, m, fa)
        return 0.5 * (a + b)

    reach = 2.0 * tilt.radius
    lo, hi = root(tilt.lo - reach, tilt.centre), root(tilt.centre, tilt.hi + reach)
    c, r = 0.5 * (lo + hi), 0.5 * (hi - lo)
    th = (np.arange(n) + 0.5) * (math.pi / n)
    lam = c - r * np.cos(th)
    v = np.sqrt(np.maximum(tilt.energy(lam) + energy, 1e-300))
    return float(2.0 * np.sum(r * np.sin(th) / v) * (math.pi / n))


def isochrony(tilt: TiltSeries, energy_scale: float, step: float = 0.02) -> float:
    """S = (E/T)·dT/dE: how many % the orbit's period changes per % of the energy scale E
    (``energy_scale``, the lock's gνA²) added to I, by a central difference of ``step``·E.
    0 for a sine (every orbit of λ̈ = −gνλ has the period T); large where the turning points
    are flat (docs/harmonics.md §6)."""
    d = step * energy_scale
    p0 = period_at_energy(tilt, 0.0)
    return (period_at_energy(tilt, d) - period_at_energy(tilt, -d)) / (2.0 * d) \
        * energy_scale / p0


@functools.lru_cache(maxsize=16)
def realize_cached(amplitude: float, period: float, phase: float,
                   harmonics: tuple[tuple[int, float, float], ...]) -> Realization:
    """:func:`realize`, once per motion (sweep workers and the design share it)."""
    return realize(amplitude, period, phase, harmonics)


def for_platform(platform) -> Realization | None:
    """The realization of ``platform.harmonics``; None for the paper's sine (empty list)."""
    if not platform.harmonics:
        return None
    return realize_cached(platform.amplitude, platform.period, platform.phase,
                          platform.harmonics)


def period_of(tilt: TiltSeries) -> float:
    """∮dλ/√h of the realized orbit, s."""
    return _period_integral(tilt)[0]


# --- the constraint family and the orbit the design uses ---------------------------------

@dataclass(frozen=True)
class SeriesShape:
    """``ConstraintFamily.shape`` with the tilt entry atan(s(λ)·ν/ν0) from the series."""

    base: ConstraintFamily
    tilt: TiltSeries

    def __call__(self, lam, nu, z_star):
        import casadi as ca
        out = list(self.base.shape(lam, nu, z_star))
        out[self.base.tilt_index] = ca.atan(self.tilt.casadi_slope(lam, nu / self.tilt.nu0))
        return tuple(out)


def constraint_family(base: ConstraintFamily, tilt: TiltSeries) -> ConstraintFamily:
    """The family ``base`` with its tilt atan(νλ) replaced by f(λ) = atan(s(λ)): the AD terms
    (5)-(12), (15a), (19), (23) of :mod:`orbitland_viz.constraints` then follow from it."""
    from .constraints import ConstraintFamily  # casadi's module: only for the design
    return ConstraintFamily(base.name, base.description + "; f from the plate's harmonics",
                            SeriesShape(base, tilt), base.tilt_index, base.rest_angles,
                            base.lateral_index, base.lateral_sign)


@dataclass(frozen=True)
class RealizedOrbit:
    """The orbit of the realized limit system, with the interface of transverse.Orbit."""

    amplitude: float
    period: float
    phase: float
    realization: Realization

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.realization.orbit(t)


def integral_of_motion(lam, lamd, real: Realization, scale: float = 1.0) -> np.ndarray:
    """(38) generalized: I = λ̇² − h(λ), zero on the realized orbit (h scaled by ν'/ν)."""
    return np.asarray(lamd, dtype=float) ** 2 - scale * real.tilt.energy(lam)


def orbit_phase(real: Realization, x: float, xdot: float, scale: float = 1.0) -> float:
    """θ of (x, ẋ) on the realized orbit: λ = c − r cos θ, λ̇ = r sin θ √(q(λ)), with q
    (and h) scaled by ``scale`` = ν'/ν."""
    t = real.tilt
    u = min(max((x - t.centre) / t.radius, -1.0), 1.0)
    rate = math.sqrt(max(scale * float(C.chebval(u, np.array(real.q_coeffs))), 1e-300))
    return math.atan2(xdot / (t.radius * rate), (t.centre - x) / t.radius)


def orbit_time(real: Realization, x: float, xdot: float, scale: float = 1.0) -> float:
    """The time in [0, T) of the realized orbit's point with the phase of (x, ẋ): the
    orbital-phase schedule of R (ERRATA 9) on a non-sinusoidal orbit."""
    th = orbit_phase(real, x, xdot, scale)
    k = np.arange(1, len(real.tau_coeffs) + 1)
    tau = real.tau_rate * th + float(np.dot(real.tau_coeffs, np.sin(k * th)))
    return float(np.mod(real.t_min + tau, real.period))
