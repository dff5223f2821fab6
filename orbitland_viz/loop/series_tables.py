"""Piecewise Chebyshev tables of the constraint's series, so the loop evaluates each in O(1)
per step instead of by a recurrence over all of its 20-150 coefficients (issue 29's speed,
docs/harmonics.md).

The interval is cut into panels (equal in θ = arccos u for the Chebyshev rows, equal in
angle for the sine sums); on each panel every row is re-expanded in a short
local Chebyshev series (:data:`DEGREE` + 1 coefficients in v ∈ [−1, 1] across the panel),
interpolated from the global series at the local Chebyshev points. The global series is
a polynomial of degree n, which varies like cos(nθ): on panels of width π/M in θ a short
local expansion converges fast once M is a fair fraction of n, whatever n.
The number of panels is doubled until every row agrees with the global series to
:data:`TOLERANCE` of the row's largest value at check points between the nodes (plain numpy,
built once per design).

The loop's rows in u = (λ − centre)/radius on [−1, 1] (S, DS, DDS, H, Q) go in one table,
their coefficients interleaved so the evaluation runs five short Clenshaw recurrences side by
side; the periodic sine sums of τ(θ) and θ(t) (TAU, THETA) in angle on [−π, π) in another.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.polynomial import chebyshev as C

#: Local degree: 13 coefficients per row and panel.
DEGREE = 12
#: Largest error of a table against its global series, relative to the row's largest |value|
#: (or the row's own round-off, :func:`chebyshev_floors`, where that is larger).
TOLERANCE = 1e-13
#: Panels: from MIN_PANELS, doubled until TOLERANCE holds; at most MAX_PANELS.
MIN_PANELS = 16
MAX_PANELS = 4096
#: Check points per panel (between the interpolation nodes, at random places, seeded).
CHECKS = 24


def chebyshev_edges(panels: int) -> np.ndarray:
    """Panel edges on [−1, 1] equally spaced in θ = arccos u (ascending in u): near the ends
    a Chebyshev series of high degree varies fastest in u, and there the panels are
    narrowest (the loop finds the panel from arccos u)."""
    return np.cos(np.pi * np.arange(panels, -1, -1) / panels)


def uniform_edges(lo: float, hi: float) -> Callable[[int], np.ndarray]:
    """Equal panels on [lo, hi] (the periodic sine sums in angle)."""
    return lambda panels: np.linspace(lo, hi, panels + 1)


def _local(func: Callable[[np.ndarray], np.ndarray], edges: np.ndarray) -> np.ndarray:
    """(panels, DEGREE + 1): the local Chebyshev coefficients of ``func`` on each panel."""
    nodes = np.cos(np.pi * (np.arange(DEGREE + 1) + 0.5) / (DEGREE + 1))   # first kind
    lo, width = edges[:-1], np.diff(edges)
    x = lo[:, None] + 0.5 * width[:, None] * (nodes[None, :] + 1.0)
    vals = func(x.ravel()).reshape(lo.size, DEGREE + 1)
    # the discrete Chebyshev transform at the first-kind points (exact for degree ≤ DEGREE)
    basis = np.cos(np.outer(np.arange(DEGREE + 1), np.arccos(nodes)))     # T_k(nodes)
    coef = vals @ basis.T * (2.0 / (DEGREE + 1))
    coef[:, 0] *= 0.5
    return coef


def on_panels(func: Callable[[np.ndarray], np.ndarray], edges: np.ndarray) -> np.ndarray:
    """(panels, DEGREE + 1): ``func``'s local Chebyshev coefficients on given panels (a row
    that must share another table's panels, such as a shape sensitivity)."""
    return _local(func, edges)


def evaluate(coef: np.ndarray, edges: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The table ``coef`` (panels, DEGREE + 1) on the panels ``edges`` at x (numpy; the
    loop's own evaluation is :func:`orbitland_viz.loop.constraint_shape.at` and
    ``angle_sum``)."""
    xs = np.asarray(x, dtype=float).ravel()
    j = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, coef.shape[0] - 1)
    v = (2.0 * xs - edges[j] - edges[j + 1]) / (edges[j + 1] - edges[j])
    return _clenshaw_rows(coef[j], v).reshape(np.shape(x))


def tabulate(funcs: Sequence[Callable[[np.ndarray], np.ndarray]],
             edges_for: Callable[[int], np.ndarray], floors: Sequence[float] | None = None,
             seed: int = 29) -> tuple[np.ndarray, np.ndarray, float]:
    """(coefficients (rows, panels, DEGREE + 1), the panels' edges, the largest error found
    over what is allowed): the fewest panels (a power of 2 from :data:`MIN_PANELS`, edges
    from ``edges_for``) for which every row of ``funcs`` is within :data:`TOLERANCE` of its
    largest |value|, or within ``floors[i]`` (m or 1/m…, the row's own evaluation error,
    :func:`chebyshev_floors`) where that is larger. Raises ValueError if
    :data:`MAX_PANELS` are not enough."""
    rng = np.random.default_rng(seed)
    panels = MIN_PANELS
    while True:
        edges = edges_for(panels)
        tabs = [_local(f, edges) for f in funcs]
        x = (edges[:-1, None] + np.diff(edges)[:, None]
             * rng.uniform(0.0, 1.0, (panels, CHECKS))).ravel()
        worst = 0.0
        for i, (f, tab) in enumerate(zip(funcs, tabs, strict=True)):
            want = f(x)
            got = evaluate(tab, edges, x)
            allowed = max(TOLERANCE * float(np.max(np.abs(want))),
                          floors[i] if floors is not None else 0.0, 1e-300)
            worst = max(worst, float(np.max(np.abs(got - want))) / allowed)
        if worst <= 1.0:
            return np.array(tabs), edges, worst
        if panels >= MAX_PANELS:
            raise ValueError(f"the series cannot be tabulated to {TOLERANCE:g} with "
                             f"{MAX_PANELS} panels (error {worst:.1e})")
        panels *= 2


def _clenshaw_rows(coef: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Σ_k coef[i, k] T_k(v[i]) for every i (vectorised Clenshaw, the loop's order)."""
    b1 = np.zeros(v.shape)
    b2 = np.zeros(v.shape)
    for k in range(coef.shape[1] - 1, 0, -1):
        b1, b2 = 2.0 * v * b1 - b2 + coef[:, k], b1
    return v * b1 - b2 + coef[:, 0]


def chebyshev_rows(rows: Sequence[np.ndarray]) -> list[Callable[[np.ndarray], np.ndarray]]:
    """Each row of Chebyshev coefficients in u as a function of u."""
    def make(c: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        return lambda u: C.chebval(u, c)
    return [make(np.asarray(r, dtype=float)) for r in rows]


def chebyshev_floors(rows: Sequence[np.ndarray]) -> list[float]:
    """How exactly each Chebyshev row can be evaluated at all: Clenshaw's round-off near
    u = ±1 grows like n²·ε·Σ|c_k| (a second derivative of a 256-term series reaches 1e-12 of
    its largest value there); a table is not asked to be closer to the row than that."""
    return [float(np.finfo(float).eps * len(r) ** 2 * np.sum(np.abs(r))) for r in rows]


def sine_rows(rows: Sequence[np.ndarray]) -> list[Callable[[np.ndarray], np.ndarray]]:
    """Each row b as the function Σ b[k−1] sin(kθ) of θ."""
    def make(b: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        k = np.arange(1, b.size + 1)
        return lambda th: np.sin(np.multiply.outer(np.asarray(th, dtype=float), k)) @ b
    return [make(np.asarray(r, dtype=float)) for r in rows]


def wrap_angle(a: float) -> float:
    """a reduced to [−π, π)."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
