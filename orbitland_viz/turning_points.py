"""How sharply the plate turns at its extremes, and how much of one harmonic keeps it sharp
enough to land on (issue 29, docs/harmonics.md §6).

On the realized orbit λ̇² = h(λ) the limit system's acceleration at a turning point is the
plate's own, λ̈*(t_ext) = −g s(λ_ext). Where it is small the turning point is nearly an
equilibrium of (3): the orbit's timing there depends strongly on its energy, the vehicle's
phase measured from (x, ẋ) swings with every energy error (the swing grows like 1/|λ̈*|),
and at λ̈* = 0 the orbit would need an infinite time to turn (the design's Gramian (42)
then vanishes). The measure used is the **sharpness**

    κ = min over the two turning points of |λ̈*(t_ext)| / (ω²·r),

r the half stroke (λ_max − λ_min)/2: κ = 1 for a sine, κ < 1 where a harmonic flattens
the turning points, κ > 1 where it sharpens them.

What bounds the landing set is not κ alone but what it does to the orbit: its
**isochrony defect** S = (E/T)·dT/dE (:func:`orbitland_viz.inverse_constraint.isochrony`),
the % change of the realized orbit's period per % of the energy gνA² added to I. A sine's
orbits all have the period T (S = 0); flat turning points make S large, and the energy
error of the descent (ERRATA 8) then drifts the phase faster than the lock holds it
(measured in docs/harmonics.md §6: landed for S ≤ 4.2, not for S ≥ 5.8, over k = 2..7).

Plain numpy on plain numbers (no scenario import): the scenario's validation uses it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from . import inverse_constraint, plate_motion
from .physics import G

Harmonic = plate_motion.Harmonic


def extremes(amplitude: float, period: float, phase: float,
             harmonics: Sequence[Harmonic]) -> tuple[tuple[float, float], tuple[float, float]]:
    """((t_max, λ_max), (t_min, λ_min)): the plate's turning points, bisected on the sign
    of λ̇*(t) between the neighbours of the largest and smallest check sample (robust
    where λ̈* vanishes there, unlike Newton's method)."""
    dt = period / plate_motion.CHECK_SAMPLES
    t = np.arange(plate_motion.CHECK_SAMPLES) * dt
    lam, _, _ = plate_motion.motion(t, amplitude, period, phase, harmonics)

    def velocity(ti: float) -> float:
        return float(plate_motion.motion(ti, amplitude, period, phase, harmonics)[1])

    out = []
    for i, rising in ((int(np.argmax(lam)), True), (int(np.argmin(lam)), False)):
        a, b = float(t[i]) - dt, float(t[i]) + dt      # λ̇ > 0 then < 0 at a max
        for _ in range(60):
            mid = 0.5 * (a + b)
            if (velocity(mid) > 0.0) == rising:
                a = mid
            else:
                b = mid
        tm = 0.5 * (a + b)
        out.append((tm, float(plate_motion.motion(tm, amplitude, period, phase,
                                                  harmonics)[0])))
    return out[0], out[1]


def sharpness(amplitude: float, period: float, phase: float,
              harmonics: Sequence[Harmonic]) -> float:
    """κ: the smaller |λ̈*| of the two turning points over a sine's ω²·r (module doc)."""
    (t_hi, l_hi), (t_lo, l_lo) = extremes(amplitude, period, phase, harmonics)
    w2 = (2 * math.pi / period) ** 2
    r = 0.5 * (l_hi - l_lo)
    acc = [abs(float(plate_motion.motion(t, amplitude, period, phase, harmonics)[2]))
           for t in (t_hi, t_lo)]
    return min(acc) / (w2 * r)


#: Below this sharpness a turning point is (nearly) an equilibrium: the orbit's period and
#: S are not computed (they diverge at κ = 0), S is taken as infinite.
KAPPA_FLOOR = 0.05


@functools.lru_cache(maxsize=256)
def isochrony_defect(amplitude: float, period: float, phase: float,
                     harmonics: tuple[Harmonic, ...]) -> float:
    """S of the realized orbit of this motion (module doc), on the realization the design
    uses (cached, so the design re-uses it); inf for κ < :data:`KAPPA_FLOOR` and where no
    orbit can be realized (h ≤ 0 between the turning points, or the period correction
    fails: a coarser realization missed some of these, which then failed in the design).
    Cached: every Scenario.replace validates its Platform again."""
    if sharpness(amplitude, period, phase, harmonics) < KAPPA_FLOOR:
        return math.inf
    try:
        real = inverse_constraint.realize_cached(amplitude, period, phase, tuple(harmonics))
    except ValueError:
        return math.inf
    nu = (2 * math.pi / period) ** 2 / G
    s = inverse_constraint.isochrony(real.tilt, G * nu * amplitude**2)
    # a huge |S| is an orbit that splits (h + I < 0 between the turning points at I < 0):
    # the period of the lower energy is not finite
    return s if math.isfinite(s) and abs(s) < SPLIT_DEFECT else math.copysign(math.inf, s)


#: Beyond this |S| the orbit of a slightly different energy does not join the turning
#: points (the period integral meets h + I ≤ 0 between them): S is taken as infinite.
SPLIT_DEFECT = 1e3


def stroke_speed(amplitude: float, period: float, phase: float,
                 harmonics: tuple[Harmonic, ...]) -> tuple[float, float]:
    """(ρ, λ): the realized orbit's slowest speed along its stroke as a fraction of a
    sine's over the same stroke, ρ = min √q(λ)/ω (q = h/((λ − λ_min)(λ_max − λ)) is ω² for
    a sine), and the λ where it is slowest. At a turning point q = |λ̈*|/r, so √q/ω = √κ
    there (κ the sharpness); a minimum in between is where the plate dawdles mid-stroke."""
    real = inverse_constraint.realize_cached(amplitude, period, phase, tuple(harmonics))
    u = np.cos(np.pi * (np.arange(1024) + 0.5) / 1024)
    q = np.polynomial.chebyshev.chebval(u, np.array(real.q_coeffs))
    j = int(np.argmin(q))
    rho = math.sqrt(max(float(q[j]), 0.0)) / (2 * math.pi / period)
    return rho, float(real.tilt.centre + real.tilt.radius * u[j])


def largest_amplitude(amplitude: float, period: float, phase: float,
                      harmonics: Sequence[Harmonic], row: int, ok_motion) -> float:
    """The largest A of row ``row`` (its k and phase kept, the other rows as they are) up
    to its current value for which ``ok_motion(rows)`` holds; 0 when even A = 0 fails.

    The predicate need not be monotone in A, so the first failing A on a grid of 8 steps
    from 0 is bracketed, then bisected 6 times (A to 1/512 of its value)."""
    k, a_now, ph = harmonics[row]

    def ok(a: float) -> bool:
        return ok_motion((*harmonics[:row], (k, a, ph), *harmonics[row + 1:]))

    if not ok(0.0):
        return 0.0
    good, bad = 0.0, a_now
    for a in np.linspace(0.0, a_now, 9)[1:]:
        if not ok(float(a)):
            bad = float(a)
            break
        good = float(a)
    else:
        return a_now
    for _ in range(6):
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if ok(mid) else (good, mid)
    return good


def tilt_acceleration(amplitude: float, period: float, phase: float,
                      harmonics: Sequence[Harmonic]) -> float:
    """max_t |d²f/dt²| along the plate's motion, rad/s², f = atan(−λ̈*/g) the tilt that
    makes the vehicle follow it (the constraint's tilt on a time-symmetric orbit, where
    −g·s(λ*) = λ̈*). The k-th harmonic adds about k⁴A_kω⁴/g: the attitude must follow the
    constraint's bends, and from a start off the orbit it crosses them faster still."""
    w = 2 * math.pi / period
    t = np.arange(plate_motion.CHECK_SAMPLES) * (period / plate_motion.CHECK_SAMPLES)
    a0 = a1 = a2 = 0.0
    for k, amp, ph in ((1, amplitude, phase), *harmonics):
        arg = k * w * t + ph
        a0 = a0 - amp * (k * w) ** 2 * np.sin(arg) / G        # λ̈*/g and its derivatives
        a1 = a1 - amp * (k * w) ** 3 * np.cos(arg) / G
        a2 = a2 + amp * (k * w) ** 4 * np.sin(arg) / G
    q = 1.0 + a0 * a0
    return float(np.max(np.abs(a2 / q - 2.0 * a0 * a1 * a1 / (q * q))))


#: What the phase lock lands on, measured over k = 2..8 on the paper's plate from the 7×7
#: starts (x0, ẋ0) ∈ [−1, 1]² (docs/harmonics.md §6):
#: |S| up to 8 (landed from every start for k = 2, 3, 5, 7; A_5 = 3 % of A_λ at S = 12.7:
#: 22 %), the sharpness κ from 0.4 (k = 8 at κ = 0.30: 53 %; k = 6 at κ = 0.25: 31 %)
#: and the tilt acceleration up to 3.8·ω² (6 rad/s² at T = 5 s; sharp high harmonics
#: beyond 5·ω² diverged from the far starts, A_7 = 0.018 m at T = 5 s: a third of them; at
#: T = 3 s 4.6·ω² landed). From a start off the orbit at speed V the tilt must follow the
#: constraint's bends (V/(ω·r))² times faster than on the orbit: for the fixed start box
#: and stroke the bound scales with ω².
MAX_ISOCHRONY_DEFECT = 8.0
MIN_SHARPNESS = 0.4
MAX_TILT_ACCELERATION = 3.8


def unflyable(amplitude: float, period: float, phase: float,
              harmonics: tuple[Harmonic, ...], phase_locked: bool = False) -> str:
    """Why the phase lock cannot land on this motion: ``"flat"`` (κ below
    :data:`MIN_SHARPNESS`, or S above :data:`MAX_ISOCHRONY_DEFECT`), ``"uneven"`` (S below
    −MAX_ISOCHRONY_DEFECT: the plate dawdles mid-stroke) and, when ``phase_locked`` (the
    bound was measured from the phase lock's start box), ``"bends"`` (tilt acceleration
    above :data:`MAX_TILT_ACCELERATION`·ω²); ``""`` when it can. Assumes one maximum and one
    minimum per period (plate_motion.velocity_sign_changes == 2)."""
    if sharpness(amplitude, period, phase, harmonics) < MIN_SHARPNESS:
        return "flat"
    s = isochrony_defect(amplitude, period, phase, tuple(harmonics))
    if s > MAX_ISOCHRONY_DEFECT:
        return "flat"
    if s < -MAX_ISOCHRONY_DEFECT:
        return "uneven"
    if phase_locked and tilt_acceleration(amplitude, period, phase, harmonics) > (
            MAX_TILT_ACCELERATION * (2 * math.pi / period) ** 2):
        return "bends"
    return ""
