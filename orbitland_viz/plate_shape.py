"""The shape of a harmonic plate motion, apart from its size and its timing.

λ*(t) = A_λ sin(ωt + ϑ_λ) + Σ A_k sin(kωt + ϑ_k) has the shape c, the harmonics' complex
ratios to the fundamental c_k = ρ_k e^{iχ_k} with ρ_k = A_k/A_λ and χ_k = ϑ_k − kϑ_λ: a plate
scaled in amplitude or shifted in time keeps it (χ_k is invariant under ϑ → ϑ + ωτ,
ϑ_k → ϑ_k + kωτ). As 2m real coordinates (ρ_k cos χ_k, ρ_k sin χ_k) it is what the plate
estimator flies (plate_estimator.shape_offsets) and what the constraint's and the gains'
sensitivities are taken along (loop.shape_sensitivity, estimation.shape_gain_tables).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np

#: Derivatives along a shape coordinate step by a fraction of ρ_k, at least of this (a
#: harmonic guessed near zero still has a step)
STEP_FLOOR = 0.01


def coordinates(amplitude: float, phase: float,
                harmonics: Sequence[tuple[int, float, float]]) -> np.ndarray:
    """(2m,) the shape c of the harmonic rows (k, A_k, ϑ_k) of a fundamental A_λ at ϑ_λ:
    ρ_k cos χ_k, ρ_k sin χ_k per row."""
    out = []
    for k, a_k, ph_k in harmonics:
        rho, chi = a_k / amplitude, ph_k - k * phase
        out += [rho * math.cos(chi), rho * math.sin(chi)]
    return np.array(out, dtype=float)


def harmonics_of(amplitude: float, phase: float, orders: Sequence[int],
                 coords: np.ndarray) -> tuple[tuple[int, float, float], ...]:
    """The rows (k, A_k, ϑ_k) whose shape is ``coords`` (the inverse of :func:`coordinates`)."""
    rows = []
    for i, k in enumerate(orders):
        x, y = float(coords[2 * i]), float(coords[2 * i + 1])
        rows.append((int(k), amplitude * math.hypot(x, y), k * phase + math.atan2(y, x)))
    return tuple(rows)


def central_steps(amplitude: float, phase: float,
                  harmonics: Sequence[tuple[int, float, float]], step: float
                  ) -> Iterator[tuple[float, tuple, tuple]]:
    """For each shape coordinate c_j of ``harmonics`` (2 per row, in :func:`coordinates`'
    order): (h, the rows at c + h e_j, the rows at c − h e_j), h = ``step``·max(ρ_k,
    STEP_FLOOR) with ρ_k the ratio of the coordinate's harmonic; a central difference
    (f(plus) − f(minus))/(2h) is then ∂f/∂c_j."""
    c0 = coordinates(amplitude, phase, harmonics)
    orders = [int(k) for k, _, _ in harmonics]
    for j in range(c0.size):
        h = step * max(math.hypot(c0[2 * (j // 2)], c0[2 * (j // 2) + 1]), STEP_FLOOR)
        sides = []
        for sign in (1.0, -1.0):
            c = c0.copy()
            c[j] += sign * h
            sides.append(harmonics_of(amplitude, phase, orders, c))
        yield h, sides[0], sides[1]
