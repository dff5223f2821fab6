"""The tilt constraint f(λ) = atan(s(λ)) of a general plate motion (docs/harmonics.md): its
terms and the orbital phases on the realized orbit, for the loop.

``general = False`` (the paper's sine) leaves every closed form (atan(νλ), c(λ), w, (38))
to :mod:`~orbitland_viz.loop.transverse_state` and :mod:`~orbitland_viz.loop.feedback`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ..scenario import MAX_HARMONICS
from .jit import helper, stage
from .series_tables import DEGREE

#: The rows of the series array that travels beside a :class:`ConstraintShape`: Chebyshev
#: coefficients (in u = (λ − centre)/radius) of s = tan f, ds/dλ, d²s/dλ², h = λ̇² on the
#: orbit and q = h/((λ − λ_min)(λ_max − λ)) (the orbit's phase rate squared, θ̇² = q); the
#: sine coefficients of τ(θ) = tau_rate·θ + Σ τ_k sin kθ (the time along the orbit from its
#: minimum) and of θ(t) = ω(t − t_min) + Σ θ_k sin(kω(t − t_min)) (the plate's orbital
#: phase). Row r holds ``lengths[r]`` coefficients, zeros after them. The loop reads them
#: through piecewise tables (:mod:`~orbitland_viz.loop.series_tables`) in the rows after
#: these: ``x_panels`` rows from ``x_row0``, one per panel of u (equal in arccos u), the
#: local coefficients of S … Q interleaved (column 5m + row) and the panel's centre and
#: 2/width after them, then ``angle_panels`` rows, one per panel of the angle on [−π, π),
#: TAU's local coefficients in columns 0…DEGREE and THETA's after them.
S, DS, DDS, H, Q, TAU, THETA = range(7)
#: the rows S … Q that :func:`at` evaluates from the first table
X_ROWS = 5
#: the shape coordinates the loop can fly (two per harmonic along x,
#: :mod:`~orbitland_viz.loop.shape_sensitivity`), and their offsets when none are flown
MAX_TERMS = 2 * MAX_HARMONICS
NO_OFFSETS = (0.0,) * MAX_TERMS
#: the columns of a sensitivity block's last row: ∂/∂c_j of the record's scalars
CENTRE, RADIUS, T_MIN, BLEND = range(4)
SCALARS = 4


class ConstraintShape(NamedTuple):
    """The tilt constraint as one typed record; its coefficients travel beside it as one
    (7, n) array (rows :data:`S` … :data:`THETA`). Built by
    :func:`orbitland_viz.loop.build.shape`.

    s and h are continued linearly (s) and consistently (h) past the turning points; ν'/ν
    scales s and h (the phase lock's modulation).

    ``alpha`` and ``beta`` fly the same motion scaled by α in amplitude and sped up by √β
    in time, the estimate of a plate whose drift scales all its amplitudes together
    (:func:`scaled`): h_αβ(λ) = βα² h(λ/α), so s_αβ(λ) = βα s(λ/α), s′ = β s′(λ/α),
    s″ = (β/α) s″(λ/α), q = β q(λ/α), the orbit's centre and radius (and the continuation's
    width) times α and its edge slope ν0 times β. 1, 1: the design's own (bit for bit).

    ``terms`` > 0 (estimation with harmonics): the series carries, from row ``sens_row0``,
    the sensitivities of every table and scalar to the shape's coordinates
    (:func:`orbitland_viz.loop.build.estimated_shape`), and the record flies the shape
    offset by ``offsets`` from the one designed (:func:`flown`).
    """

    general: bool
    centre: float
    radius: float
    #: the number of coefficients in each row of the series array
    lengths: tuple[int, int, int, int, int, int, int]
    tau_rate: float
    t_min: float
    #: past the turning points s bends to the slope nu0 over the width blend (m)
    nu0: float
    blend: float
    alpha: float = 1.0
    beta: float = 1.0
    #: the tables' first rows in the series array and their numbers of panels
    x_row0: int = 7
    x_panels: int = 1
    angle_row0: int = 8
    angle_panels: int = 1
    terms: int = 0
    sens_row0: int = 0
    offsets: tuple[float, ...] = NO_OFFSETS


@stage
def scaled(shape, alpha, beta):
    """The shape of the design's motion scaled by α in amplitude and β in rate (see
    :class:`ConstraintShape`); the series and the orbit's time τ stay the design's."""
    return ConstraintShape(shape.general, shape.centre, shape.radius, shape.lengths,
                           shape.tau_rate, shape.t_min, shape.nu0, shape.blend, alpha, beta,
                           shape.x_row0, shape.x_panels, shape.angle_row0, shape.angle_panels,
                           shape.terms, shape.sens_row0, shape.offsets)


@helper
def flown(shape, series, offsets, alpha, beta):
    """The shape offset by δc = ``offsets[:terms]`` from the one designed, scaled by α, β:
    the scalars to first order, centre + Σ δc_j ∂centre/∂c_j … (the last row of each
    sensitivity block), and δc kept in the record for :func:`at` and :func:`angle_sum`."""
    block = shape.x_panels + shape.angle_panels + 1
    centre, radius, t_min, blend = shape.centre, shape.radius, shape.t_min, shape.blend
    for j in range(shape.terms):
        d = offsets[j]
        row = shape.sens_row0 + j * block + block - 1
        centre += d * series[row, CENTRE]
        radius += d * series[row, RADIUS]
        t_min += d * series[row, T_MIN]
        blend += d * series[row, BLEND]
    o = offsets
    return ConstraintShape(shape.general, centre, radius, shape.lengths, shape.tau_rate,
                           t_min, shape.nu0, blend, alpha, beta, shape.x_row0,
                           shape.x_panels, shape.angle_row0, shape.angle_panels, shape.terms,
                           shape.sens_row0, (o[0], o[1], o[2], o[3], o[4], o[5], o[6], o[7],
                                             o[8], o[9], o[10], o[11], o[12], o[13]))


@stage
def angle_sum(shape, series, col, ang):
    """Σ b[k−1] sin(k·ang) of the sine row whose table starts at column ``col`` (0: TAU,
    DEGREE + 1: THETA), ang in [−π, π]: the panel's local Chebyshev series by Clenshaw."""
    pos = (ang + math.pi) * (shape.angle_panels / (2.0 * math.pi))
    j = min(max(int(pos), 0), shape.angle_panels - 1)
    v = 2.0 * (pos - j) - 1.0
    row = shape.angle_row0 + j
    v2 = 2.0 * v
    b1 = b2 = 0.0
    for m in range(DEGREE, 0, -1):
        b1, b2 = v2 * b1 - b2 + series[row, col + m], b1
    if shape.terms == 0:
        return v * b1 - b2 + series[row, col]
    return v * b1 - b2 + series[row, col] + angle_offsets(shape, series, col, j, v)


@stage
def angle_offsets(shape, series, col, j, v):
    """Σ δc_i ∂/∂c_i of the angle row at panel j, local coordinate v (the flown shape)."""
    block = shape.x_panels + shape.angle_panels + 1
    v2 = 2.0 * v
    total = 0.0
    for i in range(shape.terms):
        row = shape.sens_row0 + i * block + shape.x_panels + j
        b1 = b2 = 0.0
        for m in range(DEGREE, 0, -1):
            b1, b2 = v2 * b1 - b2 + series[row, col + m], b1
        total += shape.offsets[i] * (v * b1 - b2 + series[row, col])
    return total


class ShapeAt(NamedTuple):
    """The series at the vehicle's λ = x, evaluated once per step (:func:`at`) and read by
    the lock (I', θ_v) and by the transverse state (f, f′, f″, h): the rows S, DS, DDS, H
    and Q at u clamped to the orbit [−1, 1], and dl, how far x lies past the nearer edge
    (m, 0 inside)."""

    dl: float
    s: float
    ds: float
    dds: float
    h: float
    q: float


#: What a paper's (sine) run carries in place of a :class:`ShapeAt`: nothing reads it.
NO_SHAPE_AT = ShapeAt(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@stage
def x_rows(series, row, v):
    """The five rows S … Q of the x table's ``row`` at the panel's local coordinate v:
    their short Clenshaw recurrences interleaved in one pass, so the processor runs them
    side by side."""
    s1 = s2 = d1 = d2 = e1 = e2 = h1 = h2 = q1 = q2 = 0.0
    v2 = 2.0 * v
    for m in range(DEGREE, 0, -1):
        c = X_ROWS * m
        s1, s2 = v2 * s1 - s2 + series[row, c + S], s1
        d1, d2 = v2 * d1 - d2 + series[row, c + DS], d1
        e1, e2 = v2 * e1 - e2 + series[row, c + DDS], e1
        h1, h2 = v2 * h1 - h2 + series[row, c + H], h1
        q1, q2 = v2 * q1 - q2 + series[row, c + Q], q1
    return (v * s1 - s2 + series[row, S], v * d1 - d2 + series[row, DS],
            v * e1 - e2 + series[row, DDS], v * h1 - h2 + series[row, H],
            v * q1 - q2 + series[row, Q])


@helper
def at(shape, series, x):
    """The :class:`ShapeAt` of λ = x, from the table of u's panel (series_tables: within
    1e-13 of each global series' largest value, :func:`x_rows`), plus the flown shape's
    offsets times their tables on the same panel (``terms`` > 0); scaled by α, β
    (:class:`ConstraintShape`; 1, 1: the design's own, bit for bit)."""
    a, b = shape.alpha, shape.beta
    u = (x - a * shape.centre) / (a * shape.radius)
    uc = min(max(u, -1.0), 1.0)
    # the panels are equal in arccos u (narrow near the turning points, where a series
    # of high degree varies fastest), counted from u = 1
    # (max: a diverged run's NaN must read a panel, not memory before the table)
    j = min(max(int(math.acos(uc) * (shape.x_panels / math.pi)), 0), shape.x_panels - 1)
    row = shape.x_row0 + j
    end = X_ROWS * (DEGREE + 1)
    v = (uc - series[row, end]) * series[row, end + 1]
    sv, dv, ev, hv, qv = x_rows(series, row, v)
    if shape.terms > 0:     # the flown shape's offsets (flown), on the same panel
        for i in range(shape.terms):
            d = shape.offsets[i]
            r = shape.sens_row0 + i * (shape.x_panels + shape.angle_panels + 1) + j
            ds_, dd_, de_, dh_, dq_ = x_rows(series, r, v)
            sv += d * ds_
            dv += d * dd_
            ev += d * de_
            hv += d * dh_
            qv += d * dq_
    return ShapeAt((u - uc) * shape.radius * a, sv * (a * b), dv * b, ev * (b / a),
                   hv * (a * a * b), qv * b)


@helper
def tilt_terms(shape, here, scale, g):
    """f(λ), f′(λ), f″(λ) of f = atan(scale·s(λ)) and h(λ)·scale, at the λ of ``here``
    (a :class:`ShapeAt`)."""
    dl, s_e, d_e, dd_e = here.dl, here.s, here.ds, here.dds
    if dl == 0.0:
        sv = scale * s_e
        dv = scale * d_e
        ddv = scale * dd_e
        h = scale * here.h
    else:       # the restoring continuation of inverse_constraint.TiltSeries.slope
        eps, nu0 = shape.blend * shape.alpha, shape.nu0 * shape.beta
        a = abs(dl)
        sg = 1.0 if dl > 0.0 else -1.0
        ex = math.exp(-a / eps)
        sv = scale * (s_e + nu0 * dl + (d_e - nu0) * eps * (1.0 - ex) * sg)
        dv = scale * (nu0 + (d_e - nu0) * ex)
        ddv = -scale * (d_e - nu0) / eps * ex * sg
        h = scale * continued_energy(shape, here.h, s_e, d_e, dl, g)
    q1 = 1.0 + sv * sv
    return math.atan(sv), dv / q1, ddv / q1 - 2.0 * sv * dv * dv / (q1 * q1), h


@stage
def continued_energy(shape, h_e, s_e, d_e, dl, g):
    """h at dl past an edge (before the scale): h_e − 2g∫ of the continued s."""
    eps, nu0 = shape.blend * shape.alpha, shape.nu0 * shape.beta
    a = abs(dl)
    ex = math.exp(-a / eps)
    return h_e - 2.0 * g * (s_e * dl + 0.5 * nu0 * dl * dl + (
        d_e - nu0) * eps * (a - eps * (1.0 - ex)))


@helper
def energy(shape, here, scale, g):
    """h(λ)·scale at the λ of ``here`` alone (the lock's I'): :func:`tilt_terms`' h, bit
    for bit."""
    if here.dl == 0.0:
        return scale * here.h
    return scale * continued_energy(shape, here.h, here.s, here.ds, here.dl, g)


@stage
def vehicle_phase(shape, series, here, x, xd, scale):
    """The vehicle's orbital phase θ_v (λ = centre − radius·cos θ, λ̇ = radius·sin θ·θ̇)
    and the time τ(θ_v) along the orbit from its minimum; ``here`` is the
    :class:`ShapeAt` of x (its q: the orbit's θ̇² at x clamped to the orbit)."""
    rate = math.sqrt(max(scale * here.q, 1e-300))
    radius = shape.radius * shape.alpha
    ang = math.atan2(xd / (radius * rate), (shape.centre * shape.alpha - x) / radius)
    return ang, shape.tau_rate * ang + angle_sum(shape, series, 0, ang)


@stage
def plate_phase(shape, series, t, omega):
    """θ(t) of the plate's realized orbit."""
    return orbit_angle(shape, series, omega * (t - shape.t_min))


@stage
def orbit_angle(shape, series, arg):
    """θ of the realized orbit when the plate's fundamental is ``arg`` past its phase at
    the minimum (θ = 0 there): its periodic part from the angle table at ``arg`` reduced
    to [−π, π)."""
    red = arg - 2.0 * math.pi * math.floor((arg + math.pi) / (2.0 * math.pi))
    return arg + angle_sum(shape, series, DEGREE + 1, red)
