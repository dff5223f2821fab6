"""The plate's motion along x as a sum of harmonics (Section VI, docs/harmonics.md).

λ*(t) = A_λ sin(ωt + ϑ_λ) + Σ_k A_k sin(kωt + ϑ_k), ω = 2π/T, k ∈ {2, …, 8}.

Plain numpy on plain numbers (no scenario, no casadi): the scenario's validation and the
inverse design of :mod:`orbitland_viz.inverse_constraint` both use it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Harmonic = tuple[int, float, float]        # (k, A_k in m, ϑ_k in rad)
#: Samples per period for the checks on the whole motion (turning points, tilt): the
#: highest harmonic k = 8 gets 512 samples per cycle.
CHECK_SAMPLES = 4096


def motion(t, amplitude: float, period: float, phase: float,
           harmonics: Sequence[Harmonic] = ()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """λ*(t), λ̇*(t), λ̈*(t) of the plate."""
    w = 2 * math.pi / period
    t = np.asarray(t, dtype=float)
    arg = w * t + phase
    lam = amplitude * np.sin(arg)
    lamd = amplitude * w * np.cos(arg)
    lamdd = -amplitude * w**2 * np.sin(arg)
    for k, a, ph in harmonics:
        arg = k * w * t + ph
        lam = lam + a * np.sin(arg)
        lamd = lamd + a * k * w * np.cos(arg)
        lamdd = lamdd - a * (k * w) ** 2 * np.sin(arg)
    return lam, lamd, lamdd


def velocity_sign_changes(amplitude: float, period: float, phase: float,
                          harmonics: Sequence[Harmonic]) -> int:
    """How many times λ̇*(t) changes sign over one period: 2 means one max and one min."""
    t = np.arange(CHECK_SAMPLES) * (period / CHECK_SAMPLES)
    _, lamd, _ = motion(t, amplitude, period, phase, harmonics)
    s = np.sign(lamd)
    s[s == 0] = 1.0
    return int(np.count_nonzero(s != np.roll(s, 1)))


def max_tilt_slope(amplitude: float, period: float, phase: float,
                   harmonics: Sequence[Harmonic]) -> float:
    """max_t |λ̈*(t)|/g: a bound on |tan f_φ| of the constraint that realizes the motion.

    On a realized orbit λ̈ = −g tan f_φ(λ); the closest realizable orbit has
    h′(λ)/2 = the mean of the two branches' λ̈ at λ (docs/harmonics.md), so |tan f_φ| never
    exceeds the plate's largest acceleration over g. For a sine this is ν·A_λ exactly.
    """
    from .scenario import G  # scenario imports this module at load: import G at call time
    t = np.arange(CHECK_SAMPLES) * (period / CHECK_SAMPLES)
    _, _, lamdd = motion(t, amplitude, period, phase, harmonics)
    return float(np.max(np.abs(lamdd))) / G
