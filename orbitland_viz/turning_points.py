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

Plain numpy on plain numbers (no scenario import): the scenario's validation uses it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from . import plate_motion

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


def largest_amplitude(amplitude: float, period: float, phase: float,
                      harmonics: Sequence[Harmonic], row: int, minimum: float,
                      one_extremum_each) -> float:
    """The largest A of row ``row`` (its k and phase kept, the other rows as they are) up
    to its current value for which the motion keeps one maximum and one minimum
    (``one_extremum_each(harmonics)``) and κ ≥ ``minimum``; 0 when even A = 0 fails.

    κ need not be monotone in A, so the first failing A on a grid of 64 steps from 0 is
    bracketed and then bisected."""
    k, a_now, ph = harmonics[row]

    def ok(a: float) -> bool:
        rows = (*harmonics[:row], (k, a, ph), *harmonics[row + 1:])
        return one_extremum_each(rows) and sharpness(amplitude, period, phase, rows) >= minimum

    if not ok(0.0):
        return 0.0
    grid = np.linspace(0.0, a_now, 65)
    good = 0.0
    for a in grid[1:]:
        if not ok(float(a)):
            bad = float(a)
            break
        good = float(a)
    else:
        return a_now
    for _ in range(40):
        mid = 0.5 * (good + bad)
        good, bad = (mid, bad) if ok(mid) else (good, mid)
    return good
