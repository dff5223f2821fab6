"""The plate's true motion, with drifting period and amplitude (issue 13, Section VI).

λ*(t) = A(t) sin φ(t) with A(t) = A_λ + Ȧ t, T(t) = T + Ṫ t, φ(0) = ϑ_λ and a continuous
phase φ̇ = 2π/T(t). Integrating φ̇ gives the closed form

    φ(t) = ϑ_λ + (2π/Ṫ) ln(1 + Ṫ t/T)      (Ṫ ≠ 0),
    φ(t) = ϑ_λ + 2π t/T                    (Ṫ = 0, the limit Ṫ → 0),

and λ̇* = Ȧ sin φ + A φ̇ cos φ. With both rates zero every function here computes exactly
what (34) computes (:func:`orbitland_viz.constraints.orbit`), bit for bit. The lateral
motion λ_y*(t) = A_y sin(φ(t) − ϑ_λ + ϑ_y) shares the phase (same period, as in (34)).

This is the truth the verdict is judged against. The paper's controller is designed once
for (A_λ, T, ϑ_λ) and never told of the drift; with ``estimation.enabled`` it sees only
noisy samples of λ*(t) (:mod:`orbitland_viz.plate_estimator`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .constraints import orbit
from .scenario import Platform


def drifts(p: Platform) -> bool:
    """True when the period or the amplitude changes with time."""
    return p.period_rate != 0.0 or p.amplitude_rate != 0.0


def period_at(p: Platform, t: ArrayLike) -> np.ndarray:
    """T(t) = T + Ṫ t, s."""
    return p.period + p.period_rate * np.asarray(t, dtype=float)


def amplitude_at(p: Platform, t: ArrayLike) -> np.ndarray:
    """A(t) = A_λ + Ȧ t, m."""
    return p.amplitude + p.amplitude_rate * np.asarray(t, dtype=float)


def phase_at(p: Platform, t: ArrayLike) -> np.ndarray:
    """φ(t), the integral of 2π/T(t) from ϑ_λ (closed form above), rad."""
    t = np.asarray(t, dtype=float)
    if p.period_rate == 0.0:
        return (2 * np.pi / p.period) * t + p.phase
    # log1p keeps the small-Ṫ limit accurate (ln(1 + x) with x ~ 1e-6)
    return p.phase + (2 * np.pi / p.period_rate) * np.log1p(p.period_rate * t / p.period)


def position(p: Platform, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(λ*(t), λ̇*(t)), the plate's true position and velocity along x."""
    if not drifts(p):
        lam, lamd, _ = orbit(t, p.amplitude, p.period, p.phase)
        return lam, lamd
    phi = phase_at(p, t)
    amp = amplitude_at(p, t)
    phid = 2 * np.pi / period_at(p, t)
    return amp * np.sin(phi), p.amplitude_rate * np.sin(phi) + amp * phid * np.cos(phi)


def lateral_position(p: Platform, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(λ_y*(t), λ̇_y*(t)) = A_y (sin, φ̇ cos)(φ(t) − ϑ_λ + ϑ_y)."""
    if not drifts(p):
        arg = p.omega * np.asarray(t, dtype=float) + p.phase_y
        return p.amplitude_y * np.sin(arg), p.amplitude_y * p.omega * np.cos(arg)
    arg = phase_at(p, t) - p.phase + p.phase_y
    phid = 2 * np.pi / period_at(p, t)
    return p.amplitude_y * np.sin(arg), p.amplitude_y * phid * np.cos(arg)


def at(p: Platform, t: float) -> tuple[float, float, float, float, float]:
    """(λ*, λ̇*, λ_y*, λ̇_y*, ω(t)) at one instant, ω(t) = φ̇ = 2π/T(t)."""
    lam, lamd = position(p, t)
    lam_y, lamd_y = lateral_position(p, t)
    return (float(lam), float(lamd), float(lam_y), float(lamd_y),
            2 * math.pi / float(period_at(p, t)))


def truth(p: Platform, t: ArrayLike) -> np.ndarray:
    """(N, 3): the true amplitude A(t), period T(t) and phase φ(t) (rad, unwrapped)."""
    t = np.asarray(t, dtype=float)
    return np.column_stack([np.broadcast_to(amplitude_at(p, t), t.shape),
                            np.broadcast_to(period_at(p, t), t.shape), phase_at(p, t)])
