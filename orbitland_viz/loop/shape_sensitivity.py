"""How the constraint of a harmonic plate changes with the plate's shape, to first order: the
tables the loop reads to fly the shape its filter estimates (docs/estimation.md, "Flying
the estimated shape"). Plain numpy, run once per guessed shape.

The shape c of x's motion is the harmonics' complex ratios to the fundamental
(:mod:`orbitland_viz.plate_shape`), the estimator's own coordinates. The inverse design
(inverse_constraint.realize, docs/harmonics.md) maps a shape to the rows the loop reads: S,
DS, DDS, H and Q in u = (λ − centre)/radius on the orbit's own [−1, 1], the sine sums TAU(θ)
and THETA(arg), and the scalars centre, radius, t_min and the continuation's width. Each is
a smooth function of c at a fixed u (or angle): the turning points always sit at u = ±1, so
the derivative at fixed u has no edge that moves. The derivative ∂F/∂c_j is a central
difference of two inverse designs, c ± h e_j, tabulated on the panels of the base design
(the same u and angle panels, so the loop evaluates it with the base's panel and local
coordinate).
The flown shape is then

    F(c + δc) ≈ F(c) + Σ_j δc_j ∂F/∂c_j,

exact to O(|δc|²) (tests/test_shape_sensitivity.py: against inverse designs made afresh,
the error falls 4x when δc halves).

The scalars ν0 (ω²/g) and the orbit's time rate T/(2π) do not depend on the shape.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.polynomial import chebyshev as C

from .. import inverse_constraint
from ..plate_shape import central_steps
from . import constraint_shape as cs
from . import series_tables

#: Central-difference step, as a fraction of the harmonic's ratio ρ_k (at least of
#: plate_shape.STEP_FLOOR): small enough that the O(h²) truncation is far below the first
#: order's own O(δc²) error, large enough that the inverse design's round-off (its fit,
#: ~1e-12 m²/s²) divided by h stays ~1e-9.
STEP = 1e-3


def constraint_rows(real: inverse_constraint.Realization) -> tuple[np.ndarray, ...]:
    """The seven rows of :mod:`~orbitland_viz.loop.constraint_shape` (S … THETA) of a
    realization: Chebyshev coefficients in u of s, s′, s″, h, q, then the sine coefficients
    of τ(θ) and θ(t)."""
    t = real.tilt
    s_c = np.array(t.s_coeffs)
    ds = C.chebder(s_c) / t.radius
    dds = C.chebder(ds) / t.radius
    theta_b = inverse_constraint.trim_coefficients(np.array(real.theta_coeffs[1]))
    return (s_c, ds, dds, np.array(t.h_coeffs), np.array(real.q_coeffs),
            np.array(real.tau_coeffs), theta_b)


def scalars(real: inverse_constraint.Realization) -> np.ndarray:
    """(constraint_shape.SCALARS,) centre, radius, t_min and the continuation's width of a
    realization, in the columns that constraint_shape.flown reads."""
    t = real.tilt
    out = np.empty(cs.SCALARS)
    out[cs.CENTRE], out[cs.RADIUS], out[cs.T_MIN], out[cs.BLEND] = (t.centre, t.radius,
                                                                    real.t_min, t.blend)
    return out


def _difference(plus: Sequence[np.ndarray], minus: Sequence[np.ndarray], h: float
                ) -> list[np.ndarray]:
    """(plus − minus)/(2h) row by row, each padded to the longer one (the series' lengths
    differ from one design to the next: their tails are trimmed below 1e-10)."""
    out = []
    for a, b in zip(plus, minus, strict=True):
        n = max(a.size, b.size)
        out.append((np.pad(a, (0, n - a.size)) - np.pad(b, (0, n - b.size))) / (2.0 * h))
    return out


class Sensitivity:
    """∂/∂c_j of every row and scalar, for one coordinate j, from the global rows' central
    difference ``rows``: ``x`` (5, panels, DEGREE + 1) on the base's u panels, ``angle``
    (2, panels, DEGREE + 1) on its angle panels, ``scalars`` (constraint_shape.SCALARS,)."""

    def __init__(self, rows: list[np.ndarray], scal: np.ndarray, x_edges: np.ndarray,
                 angle_edges: np.ndarray) -> None:
        self.scalars = scal
        self.x = np.array([series_tables.on_panels(f, x_edges)
                           for f in series_tables.chebyshev_rows(rows[:cs.X_ROWS])])
        self.angle = np.array([series_tables.on_panels(f, angle_edges)
                               for f in series_tables.sine_rows(rows[cs.TAU:])])


def sensitivities(amplitude: float, period: float, phase: float,
                  harmonics: Sequence[tuple[int, float, float]], x_edges: np.ndarray,
                  angle_edges: np.ndarray) -> list[Sensitivity]:
    """One :class:`Sensitivity` per coordinate of the shape of ``harmonics`` (2 per row),
    by central differences of the inverse design (:data:`STEP`)."""
    out = []
    for h, plus, minus in central_steps(amplitude, phase, harmonics, STEP):
        reals = [inverse_constraint.realize(amplitude, period, phase, rows)
                 for rows in (plus, minus)]
        rows = _difference(constraint_rows(reals[0]), constraint_rows(reals[1]), h)
        scal = (scalars(reals[0]) - scalars(reals[1])) / (2.0 * h)
        out.append(Sensitivity(rows, scal, x_edges, angle_edges))
    return out
