"""The plate's true motion along x: a sum of harmonics (Section VI, docs/harmonics.md),
and a drifting period and amplitude (issue 13, docs/estimation.md).

λ*(t) = A_λ sin(ωt + ϑ_λ) + Σ_k A_k sin(kωt + ϑ_k), ω = 2π/T, k ∈ {2, …, 8}.

Drifting: λ*(t) = A(t) sin φ(t) with A(t) = A_λ + Ȧ t, T(t) = T + Ṫ t, φ(0) = ϑ_λ and a
continuous phase φ̇ = 2π/T(t). Integrating φ̇ gives the closed form

    φ(t) = ϑ_λ + (2π/Ṫ) ln(1 + Ṫ t/T)      (Ṫ ≠ 0),
    φ(t) = ϑ_λ + 2π t/T                    (Ṫ = 0, the limit Ṫ → 0),

and λ̇* = Ȧ sin φ + A φ̇ cos φ. With both rates zero every function here computes exactly
what (34) computes, bit for bit. The lateral motion λ_y*(t) = A_y sin(φ(t) − ϑ_λ + ϑ_y)
shares the phase. The paper's controller is designed once for (A_λ, T, ϑ_λ) and never
told of the drift; with ``estimation.enabled`` it sees only noisy samples of λ*(t)
(:mod:`orbitland_viz.plate_estimator`). Drift and harmonics are not combined (the scenario
refuses it).

Plain numpy on plain numbers and duck-typed platforms (no scenario import, no casadi):
the scenario's validation and the inverse design of
:mod:`orbitland_viz.inverse_constraint` both use it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from .physics import G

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
    lamd = amplitude * w * np.cos(arg)
    lamdd = -amplitude * w**2 * np.sin(arg)
    for k, a, ph in harmonics:
        arg = k * w * t + ph
        lamd = lamd + a * k * w * np.cos(arg)
        lamdd = lamdd - a * (k * w) ** 2 * np.sin(arg)
    return displacement(t, amplitude, period, phase, harmonics), lamd, lamdd


def displacement(t, amplitude: float, period: float, phase: float,
                 harmonics: Sequence[Harmonic] = ()) -> np.ndarray:
    """λ*(t) alone (a run's plate track: a third of :func:`motion`'s sines), bit for bit
    :func:`motion`'s."""
    w = 2 * math.pi / period
    t = np.asarray(t, dtype=float)
    lam = amplitude * np.sin(w * t + phase)
    for k, a, ph in harmonics:
        lam = lam + a * np.sin(k * w * t + ph)
    return lam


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
    t = np.arange(CHECK_SAMPLES) * (period / CHECK_SAMPLES)
    _, _, lamdd = motion(t, amplitude, period, phase, harmonics)
    return float(np.max(np.abs(lamdd))) / G


# --- the drifting plate (issue 13) ------------------------------------------------------

def drifts(p) -> bool:
    """True when the period or the amplitude changes with time."""
    return p.period_rate != 0.0 or p.amplitude_rate != 0.0


def period_at(p, t: ArrayLike) -> np.ndarray:
    """T(t) = T + Ṫ t, s."""
    return p.period + p.period_rate * np.asarray(t, dtype=float)


def amplitude_at(p, t: ArrayLike) -> np.ndarray:
    """A(t) = A_λ + Ȧ t, m."""
    return p.amplitude + p.amplitude_rate * np.asarray(t, dtype=float)


def phase_at(p, t: ArrayLike) -> np.ndarray:
    """φ(t), the integral of 2π/T(t) from ϑ_λ (closed form above), rad."""
    t = np.asarray(t, dtype=float)
    if p.period_rate == 0.0:
        return (2 * np.pi / p.period) * t + p.phase
    # log1p keeps the small-Ṫ limit accurate (ln(1 + x) with x ~ 1e-6)
    return p.phase + (2 * np.pi / p.period_rate) * np.log1p(p.period_rate * t / p.period)


def position(p, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(λ*(t), λ̇*(t)), the plate's true position and velocity along x."""
    if not drifts(p):
        lam, lamd, _ = motion(t, p.amplitude, p.period, p.phase)
        return lam, lamd
    phi = phase_at(p, t)
    amp = amplitude_at(p, t)
    phid = 2 * np.pi / period_at(p, t)
    return amp * np.sin(phi), p.amplitude_rate * np.sin(phi) + amp * phid * np.cos(phi)


def lateral_position(p, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(λ_y*(t), λ̇_y*(t)) = A_y (sin, φ̇ cos)(φ(t) − ϑ_λ + ϑ_y)."""
    if not drifts(p):
        arg = p.omega * np.asarray(t, dtype=float) + p.phase_y
        return p.amplitude_y * np.sin(arg), p.amplitude_y * p.omega * np.cos(arg)
    arg = phase_at(p, t) - p.phase + p.phase_y
    phid = 2 * np.pi / period_at(p, t)
    return p.amplitude_y * np.sin(arg), p.amplitude_y * phid * np.cos(arg)


def at(p, t: float) -> tuple[float, float, float, float, float]:
    """(λ*, λ̇*, λ_y*, λ̇_y*, ω(t)) at one instant, ω(t) = φ̇ = 2π/T(t)."""
    lam, lamd = position(p, t)
    lam_y, lamd_y = lateral_position(p, t)
    return (float(lam), float(lamd), float(lam_y), float(lamd_y),
            2 * math.pi / float(period_at(p, t)))


def truth(p, t: ArrayLike) -> np.ndarray:
    """(N, 3): the true amplitude A(t), period T(t) and phase φ(t) (rad, unwrapped)."""
    t = np.asarray(t, dtype=float)
    return np.column_stack([np.broadcast_to(amplitude_at(p, t), t.shape),
                            np.broadcast_to(period_at(p, t), t.shape), phase_at(p, t)])
