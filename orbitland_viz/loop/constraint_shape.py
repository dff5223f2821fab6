"""The tilt constraint f(λ) = atan(s(λ)) of a general plate motion (docs/harmonics.md): its
terms and the orbital phases on the realized orbit, for the loop.

``general = False`` (the paper's sine) leaves every closed form (atan(νλ), c(λ), w, (38))
to :mod:`~orbitland_viz.loop.transverse_state` and :mod:`~orbitland_viz.loop.feedback`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .jit import helper, stage

#: The rows of the series array that travels beside a :class:`ConstraintShape`: Chebyshev
#: coefficients (in u = (λ − centre)/radius) of s = tan f, ds/dλ, d²s/dλ², h = λ̇² on the
#: orbit and q = h/((λ − λ_min)(λ_max − λ)) (the orbit's phase rate squared, θ̇² = q); the
#: sine coefficients of τ(θ) = tau_rate·θ + Σ τ_k sin kθ (the time along the orbit from its
#: minimum) and of θ(t) = ω(t − t_min) + Σ θ_k sin(kω(t − t_min)) (the plate's orbital
#: phase). Row r holds ``lengths[r]`` coefficients, zeros after them.
S, DS, DDS, H, Q, TAU, THETA = range(7)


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


@stage
def scaled(shape, alpha, beta):
    """The shape of the design's motion scaled by α in amplitude and β in rate (see
    :class:`ConstraintShape`); the series and the orbit's time τ stay the design's."""
    return ConstraintShape(shape.general, shape.centre, shape.radius, shape.lengths,
                           shape.tau_rate, shape.t_min, shape.nu0, shape.blend, alpha, beta)


@helper
def cheb(shape, series, row, u):
    """Σ c_k T_k(u) of the series in ``row``, by Clenshaw's recurrence."""
    b1 = 0.0
    b2 = 0.0
    for k in range(shape.lengths[row] - 1, 0, -1):
        b1, b2 = 2.0 * u * b1 - b2 + series[row, k], b1
    return u * b1 - b2 + series[row, 0]


@helper
def sines(shape, series, row, x):
    """Σ b[k−1] sin(kx), k = 1.., of the row's b, by the recurrence
    sin((k+1)x) = 2cos x sin kx − sin((k−1)x)."""
    c2 = 2.0 * math.cos(x)
    s_prev, s_cur = 0.0, math.sin(x)
    acc = 0.0
    for k in range(shape.lengths[row]):
        acc += series[row, k] * s_cur
        s_prev, s_cur = s_cur, c2 * s_cur - s_prev
    return acc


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


@helper
def at(shape, series, x):
    """The :class:`ShapeAt` of λ = x: the five Clenshaw recurrences interleaved in one
    pass, so the processor runs them side by side (one recurrence's latency instead of
    five). Bit for bit :func:`cheb` of each row: past a row's length its coefficients are
    the zeros the series array is padded with, which leave b1 = b2 = 0."""
    a, b = shape.alpha, shape.beta
    u = (x - a * shape.centre) / (a * shape.radius)
    uc = min(max(u, -1.0), 1.0)
    n = max(max(max(shape.lengths[S], shape.lengths[DS]),
                max(shape.lengths[DDS], shape.lengths[H])), shape.lengths[Q])
    s1 = s2 = d1 = d2 = e1 = e2 = h1 = h2 = q1 = q2 = 0.0
    u2 = 2.0 * uc
    for k in range(n - 1, 0, -1):
        s1, s2 = u2 * s1 - s2 + series[S, k], s1
        d1, d2 = u2 * d1 - d2 + series[DS, k], d1
        e1, e2 = u2 * e1 - e2 + series[DDS, k], e1
        h1, h2 = u2 * h1 - h2 + series[H, k], h1
        q1, q2 = u2 * q1 - q2 + series[Q, k], q1
    return ShapeAt((u - uc) * shape.radius * a, (uc * s1 - s2 + series[S, 0]) * (a * b),
                   (uc * d1 - d2 + series[DS, 0]) * b, (uc * e1 - e2 + series[DDS, 0]) * (b / a),
                   (uc * h1 - h2 + series[H, 0]) * (a * a * b), (uc * q1 - q2 + series[Q, 0]) * b)


@stage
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


@stage
def energy(shape, here, scale, g):
    """h(λ)·scale at the λ of ``here`` alone (the lock's I'): :func:`tilt_terms`' h, bit
    for bit."""
    if here.dl == 0.0:
        return scale * here.h
    return scale * continued_energy(shape, here.h, here.s, here.ds, here.dl, g)


@helper
def vehicle_phase(shape, series, here, x, xd, scale):
    """The vehicle's orbital phase θ_v (λ = centre − radius·cos θ, λ̇ = radius·sin θ·θ̇)
    and the time τ(θ_v) along the orbit from its minimum; ``here`` is the
    :class:`ShapeAt` of x (its q: the orbit's θ̇² at x clamped to the orbit)."""
    rate = math.sqrt(max(scale * here.q, 1e-300))
    radius = shape.radius * shape.alpha
    ang = math.atan2(xd / (radius * rate), (shape.centre * shape.alpha - x) / radius)
    return ang, shape.tau_rate * ang + sines(shape, series, TAU, ang)


@helper
def plate_phase(shape, series, t, omega):
    """θ(t) of the plate's realized orbit."""
    return orbit_angle(shape, series, omega * (t - shape.t_min))


@helper
def orbit_angle(shape, series, arg):
    """θ of the realized orbit when the plate's fundamental is ``arg`` past its phase at
    the minimum (θ = 0 there)."""
    return arg + sines(shape, series, THETA, arg)
